# No fluid section: a case that only holds grains.
name: "silo: grains"
domain: {min: [0, 0, 0], max: [1, 1, 2], periodic: [x]}
walls:
  - name: floor
    shape:
      plane: {point: [0, 0, 0], normal: [0, 0, 1]}
  - name: gate
    stage: settle
    shape:
      plane: {point: [0.5, 0, 0], normal: [-1, 0, 0]}
grains:
  model: hertz-mindlin
  materials:
    - name: glass
      density: 2500
      young: 6.0e7
      poisson: 0.22
      friction: 0.4
      wall: {friction: 0.6}
    - name: steel
      density: 7800
      young: 2.0e8
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.5, 1, 1]}
      material: steel
      diameter: 0.01
      diameter_max: 0.012
      fill: random
      count: 100
      seed: 7
time:
  end: 0.5
  settle: 0.2
output:
  interval: 0.1
