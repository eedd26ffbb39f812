# Liquid and grains without gravity, the walls far beyond every kernel
# (tests/test_couple.c): a blob of liquid moving along +x through a block of
# grains moving the other way, so that drag and pressure act in every pair.
# Total momentum must stay constant to round-off.
name: couple-box
gravity: [0, 0, 0]

walls:
  - name: far
    shape:
      box: {min: [-0.1, -0.1, -0.1], max: [0.14, 0.14, 0.14]}

fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.004
  sound_speed: 5
  gamma_grid_dx: -1          # flat-wall table: the walls are never near
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.04, 0.04, 0.04]}
      velocity: [0.1, 0, 0]

grains:
  materials:
    - name: glass
      density: 2500
      stiffness: 1.0e3
  regions:
    - shape:
        box: {min: [0.01, 0.01, 0.01], max: [0.03, 0.03, 0.03]}
      material: glass
      diameter: 0.002
      spacing: 0.0035
      jitter: 0.3
      velocity: [-0.1, 0.05, 0]

time:
  end: 1.0
  max_steps: 1000

output:
  interval: 0.1
