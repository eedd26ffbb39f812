# Only the required keys: everything else takes its default.
walls:
  - shape:
      box: {min: [0, 0, 0], max: [1, 0.5, 0.6]}
fluid:
  density: 1000
  dx: 0.01
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.4, 0.5, 0.3]}
time:
  end: 1.0
output:
  interval: 0.01
