# The restart tests' case (tests/test_restart.c): a small wet drum that turns
# from t = 0 — liquid, grains in contact with each other and with a moving
# wall, the coupling, and an averaging probe whose window is open — so that a
# checkpoint has every kind of state to carry.
name: restart
gravity: [0, 0, -9.81]

walls:
  - name: drum
    shape:
      cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
    motion:
      centre: [0, 0, 0]
      axis: [0, -1, 0]
      angular_velocity: 3.14159265358979

grains:
  model: linear
  materials:
    - name: glass
      density: 2500
      restitution: 0.5
      friction: 0.4
      rolling_friction: 0.1
      stiffness: 1.0e3
      wall: {friction: 0.8, rolling_friction: 0.2}
  regions:
    - shape:
        intersection:
          - cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
          - box: {min: [-0.06, -0.01, -0.06], max: [0.06, 0.04, 0.015]}
      material: glass
      diameter: 0.003
      fill: random
      count: 200
      seed: 7

fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.008
  sound_speed: 10
  regions:
    - shape:
        intersection:
          - cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
          - box: {min: [-0.06, -0.01, -0.06], max: [0.06, 0.04, 0.008]}

time:
  end: 1.0
  settle: 0.05
  settle_speed: 0.005
  settle_liquid: 0.01

output:
  interval: 0.002

checkpoint:
  every_steps: 10

probes:
  - name: drum
    grid: {min: [-0.05, 0, -0.05], max: [0.05, 0.03, 0.05], cells: [10, 1, 10]}
    average: {start: 0, end: 1.0, every: 0.001}
