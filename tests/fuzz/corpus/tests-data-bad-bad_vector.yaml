walls:
  - shape:
      box: {min: [0, 0, 0], max: [1, 1, 1]}
fluid:
  density: 1000
  dx: 0.01
  regions:
    - shape:
        box: {min: [0, 0], max: [0.5, 0.5, 0.5]}
time:
  end: 1
output:
  interval: 0.1
