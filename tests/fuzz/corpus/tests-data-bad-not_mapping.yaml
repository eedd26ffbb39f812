walls:
  - shape: [1, 2, 3]
time:
  end: 1
output:
  interval: 0.1
