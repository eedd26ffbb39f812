# The solid–liquid dam break (Sun, Sakai & Yamada 2013, §8A of docs/method.md):
# a closed tank 0.30 x 0.05 x 0.15 m; behind a gate at x = 0.05 m a bed of
# glass beads (d = 2.7 mm) settles to about 0.05 m, then water fills the
# column to 0.10 m, its masses taken from the bed's voidage so that it starts
# at rest; the gate goes at t = 0. validation/dambreak_solid_liquid.py plots
# front_fluid and front_solid (diagnostics.csv) in Z = x/a, T = t sqrt(2g/a)
# beside Martin & Moyce's pure-water fronts, and three snapshots.
name: dambreak-solid-liquid
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.30, 0.05, 0.15]}
  - name: gate
    stage: settle            # stands while the beads settle; removed at t = 0
    shape:
      plane: {point: [0.05, 0, 0], normal: [-1, 0, 0]}

fluid:
  density: 1000              # kg/m^3
  viscosity: 1.0e-3          # Pa s
  dx: 0.0025                 # m: 16 000 particles in the column
  artificial_viscosity: 0.02
  wall_shear: no-slip
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.05, 0.05, 0.10]}

grains:
  model: linear
  materials:
    - name: glass
      density: 2500
      restitution: 0.9
      friction: 0.3
      stiffness: 1.0e3       # N/m: soft, t_c = 0.36 ms
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.05, 0.05, 0.10]}
      material: glass
      diameter: 0.0027
      fill: random
      count: 7000            # settles to a packed bed about 0.05 m high
      seed: 1

coupling:
  drag: gidaspow
  length: 0.0056             # h_c = 1.5 h: the default 2h (7.5 mm) is smoother but 1.7x slower
                             # and would not finish in 15 min on 2 cores (docs/performance.md)

time:
  end: 1.0
  settle: 1.0                # s at most: ends once every bead has stayed slower than settle_speed for sqrt(2 d/g)
  settle_speed: 0.01

output:
  interval: 0.02
  front: +x
