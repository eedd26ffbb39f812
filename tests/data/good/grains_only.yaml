# No fluid section: a case that will only hold grains.
name: "silo: grains"
domain: {min: [0, 0, 0], max: [1, 1, 2]}
walls:
  - name: floor
    shape:
      plane: {point: [0, 0, 0], normal: [0, 0, 1]}
time:
  end: 0.5
output:
  interval: 0.1
