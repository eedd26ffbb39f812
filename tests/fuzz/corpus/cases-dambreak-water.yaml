# Water dam break in the geometry of Martin & Moyce (1952): a square column,
# a = 0.05715 m wide and deep and 2a high, at the closed end of a channel of
# width a. The front x(t) is compared with the experiment by
# validation/dambreak_water.py in Z = x/a, T = t sqrt(2g/a).
name: dambreak-water
gravity: [0, 0, -9.81]

walls:
  - name: channel
    shape:
      box: {min: [0, 0, 0], max: [0.45, 0.05715, 0.15]}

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
