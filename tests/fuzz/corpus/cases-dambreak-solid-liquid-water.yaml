# The pure-water twin of the solid–liquid dam break: the same tank and the
# same 0.05 x 0.05 x 0.10 m water column, without beads. Its front is the
# dashed line beside the solid–liquid fronts (validation/dambreak_solid_liquid.py
# --water-diag): the difference is what the bed does to the liquid.
name: dambreak-solid-liquid-water
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.30, 0.05, 0.15]}

fluid:
  density: 1000              # kg/m^3
  viscosity: 1.0e-3          # Pa s
  dx: 0.0025                 # m: 16 000 particles, as in the solid–liquid case
  artificial_viscosity: 0.02
  wall_shear: no-slip
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.05, 0.05, 0.10]}

time:
  end: 1.0

output:
  interval: 0.02
  front: +x
