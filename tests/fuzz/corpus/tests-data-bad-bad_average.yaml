walls:
  - shape:
      box: {min: [0, 0, 0], max: [1, 1, 1]}
time:
  end: 1
output:
  interval: 0.1
probes:
  - name: avg
    grid: {min: [0, 0, 0], max: [1, 1, 1], cells: [2, 2, 2]}
    # the window closes before it opens
    average: {start: 4, end: 3}
