# A water column held by a gate that is lifted at 1 m/s from t = 0.05 s
# (walls with different motions bound the liquid; after a 0.2 s settling): the
# tank stands still, the gate is a second body. It sits on the floor without
# entering it, so the two walls' shares of a kernel never overlap.
name: gate-lift
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.2, 0.04, 0.12]}
  - name: gate
    shape:
      box: {min: [0.05, 0, 0], max: [0.056, 0.04, 0.3]}
      side: outside
    motion:
      velocity: [0, 0, 1.0]
      start: 0.05
      end: 0.25

fluid:
  density: 1000
  dx: 0.004
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.05, 0.04, 0.08]}

time:
  end: 0.3
  settle: 0.2

output:
  interval: 0.025
  front: +x
