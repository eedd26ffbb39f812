walls:
  - shape:
      cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
    motion:
      angular_velocity: 3.0
grains:
  materials:
    - name: glass
      density: 2500
  regions:
    - shape:
        box: {min: [-0.02, 0, -0.04], max: [0.02, 0.03, 0]}
      diameter: 0.003
time:
  end: 1.0
output:
  interval: 0.1
