# Water at rest in a vertical cylinder (tests/test_cli.c): the lattice the
# liquid is filled on is cut by the curved wall, so the liquid is far from its
# discrete equilibrium at first and needs a settling stage much longer than a
# box's (run.log reports what is left of it at t = 0; docs/physics-notes.md).
name: cylinder-tank
gravity: [0, 0, -9.81]

walls:
  - name: mantle
    shape:
      cylinder: {p0: [0, 0, -0.02], p1: [0, 0, 0.2], radius: 0.05}
  - name: floor
    shape:
      plane: {point: [0, 0, 0], normal: [0, 0, 1]}

fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.01                   # m: 600 particles
  artificial_viscosity: 0.02
  regions:
    - shape:
        box: {min: [-0.05, -0.05, 0], max: [0.05, 0.05, 0.1]}

time:
  end: 0.01
  settle: 0.05               # s: far too short for this tank

output:
  interval: 0.01
