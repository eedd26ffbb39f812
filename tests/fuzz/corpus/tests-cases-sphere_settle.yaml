# One sphere released at rest in still liquid (tests/test_couple_runs.c):
# its terminal velocity against the drag law's, for particle Reynolds numbers
# set by the liquid's viscosity (--set fluid.viscosity=...). The walls are 40 mm
# from the sphere, beyond its coupling kernel (support 2 h_c = 24 mm).
name: sphere-settle
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.08, 0.08, 0.14]}

fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.004
  artificial_viscosity: 0.02
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.08, 0.08, 0.12]}

grains:
  materials:
    - name: glass
      density: 2500
      stiffness: 1.0e3
  regions:
    - shape:
        box: {min: [0.0385, 0.0385, 0.0985], max: [0.0415, 0.0415, 0.1015]}
      material: glass
      diameter: 0.002
      spacing: 0.003
      jitter: 0

coupling:
  drag: schiller-naumann

time:
  end: 0.2
  settle_liquid: 0.1         # s: the liquid finds its discrete rest around the sphere held still

output:
  interval: 0.01
