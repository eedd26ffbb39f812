walls:
  - name: tank
    shape:
      mesh: {file: nope.stl, grid_dx: 0.01}
time:
  end: 1
output:
  interval: 0.1
