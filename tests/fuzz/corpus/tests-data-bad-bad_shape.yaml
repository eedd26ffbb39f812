walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [1, 1, 1]}
      sphere: {center: [0, 0, 0], radius: 1}
time:
  end: 1
output:
  interval: 0.1
