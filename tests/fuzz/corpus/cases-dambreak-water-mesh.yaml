# cases/dambreak-water.yaml with its channel from a triangle mesh
# (cases/meshes/channel.stl, written by scripts/make-meshes.py): the same box as
# 12 triangles, sampled on a grid of half the particle spacing. At dx = 5 mm its
# front must follow the analytic case within 1 % (tests/test_mesh_cases.c).
# Water dam break in the geometry of Martin & Moyce (1952): a square column,
# a = 0.05715 m wide and deep and 2a high, at the closed end of a channel of
# width a. The front x(t) is compared with the experiment by
# validation/dambreak_water.py in Z = x/a, T = t sqrt(2g/a).
name: dambreak-water-mesh
gravity: [0, 0, -9.81]

walls:
  - name: channel
    shape:
      mesh: {file: meshes/channel.stl}   # grid_dx: dx/2 by default

fluid:
  density: 1000              # kg/m^3
  viscosity: 1.0e-3          # Pa s
  dx: 0.0025                 # m: ~24 000 particles
  artificial_viscosity: 0.02
  wall_shear: no-slip
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.05715, 0.05715, 0.1143]}

time:
  end: 0.3                   # s: T = 5.5; the front reaches x = 7a

output:
  interval: 0.01
  front: +x

probes:
  - name: p_corner
    point: [0.005, 0.028575, 0.005]
    quantity: pressure
