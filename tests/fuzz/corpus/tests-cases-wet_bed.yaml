# A packed bed of glass beads under still water in a small closed tank
# (tests/test_couple_runs.c): settled dry, then water filled to 0.06 m with
# its masses from the bed's voidage. It must stay at rest and the liquid
# pressure hydrostatic.
name: wet-bed
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.04, 0.04, 0.08]}

fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.0025
  artificial_viscosity: 0.02
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.04, 0.04, 0.06]}

grains:
  materials:
    - name: glass
      density: 2500
      restitution: 0.9
      friction: 0.3
      stiffness: 1.0e3
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.04, 0.04, 0.04]}
      material: glass
      diameter: 0.003
      fill: random
      count: 1300
      seed: 3

time:
  end: 0.2
  settle: 0.6
  settle_speed: 0.01
  settle_liquid: 0.1         # s: then the liquid settles around the bed held still

output:
  interval: 0.01

probes:
  - {name: p_01, point: [0.02, 0.02, 0.01], quantity: pressure}
  - {name: p_03, point: [0.02, 0.02, 0.03], quantity: pressure}
  - {name: p_05, point: [0.02, 0.02, 0.05], quantity: pressure}
