# One glass sphere (d = 10 mm) dropped from rest onto a floor: it bounces
# with the restitution e = 0.9 of its contact with the wall, so each rebound
# reaches e^2 = 0.81 of the height before. ke_solid in diagnostics.csv shows
# the energy lost per bounce; solid.pvd the sphere (glyph by diameter).
name: bounce
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.05, 0.05, 0.1]}

grains:
  model: linear
  materials:
    - name: glass
      density: 2500          # kg/m^3
      restitution: 0.9
      friction: 0.3
      stiffness: 1.0e4       # N/m: soft, t_c = 1.1 ms
  regions:
    - shape:                 # a box that holds exactly one lattice point
        box: {min: [0.02, 0.02, 0.045], max: [0.0305, 0.0305, 0.0555]}
      material: glass
      diameter: 0.010
      spacing: 0.0105
      jitter: 0

time:
  end: 1.0

output:
  interval: 0.005
