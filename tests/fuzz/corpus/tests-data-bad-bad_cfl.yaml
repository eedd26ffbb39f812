walls:
  - shape:
      box: {min: [0, 0, 0], max: [1, 1, 1]}
time:
  end: 1
  cfl: 0
output:
  interval: 0.1
