# Hindered settling (validation/hindered_settling.py): a uniform suspension of
# 1 mm glass beads in a viscous liquid (μ = 0.03 Pa s: a single bead settles at
# Re ≈ 0.9) fills a closed box; the beads' mean settling speed at solid
# fraction φ (--set grains.regions.0.solid_fraction=...) against the single
# bead's, U/u_t = ε^n, beside Richardson & Zaki (1954) and the exponent the
# drag law implies.
name: hindered-settling
gravity: [0, 0, -9.81]

walls:
  - name: box
    shape:
      box: {min: [0, 0, 0], max: [0.04, 0.04, 0.07]}

fluid:
  density: 1000
  viscosity: 0.03
  dx: 0.002
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.04, 0.04, 0.06]}

grains:
  materials:
    - name: glass
      density: 2500
      stiffness: 1.0e2
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.04, 0.04, 0.06]}
      material: glass
      diameter: 0.001
      fill: random
      solid_fraction: 0.1
      seed: 7

coupling:
  drag: gidaspow

time:
  end: 0.04
  settle_liquid: 0.05        # s: the liquid settles around the suspension held still (0.01 left it at 38 % of g from rest, run.log)

output:
  interval: 0.002
  vtk: false
