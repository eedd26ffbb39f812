# A run made to fail (tests/test_faults.c): a tiny water column released in
# a box with a sound speed far below its flow speed (sqrt(2 g H) = 0.9 m/s
# against c0 = 0.3 m/s) and the largest time-step factors, so that the step
# is far too large for what the flow does. The density bounds are opened
# wide, so that it runs on to a breakdown (a particle through a wall, a
# non-finite state or a collapsed step); the tests narrow them with --set.
name: unstable
gravity: [0, 0, -9.81]

walls:
  - name: box
    shape:
      box: {min: [0, 0, 0], max: [0.08, 0.02, 0.06]}

fluid:
  density: 1000
  dx: 0.004                  # 10 x 5 x 10 = 500 particles
  sound_speed: 0.3           # m/s: far too low
  density_ratio_min: 0
  density_ratio_max: 1.0e6
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.04, 0.02, 0.04]}

time:
  end: 0.5
  cfl: 1
  force_factor: 1

output:
  interval: 0.01
