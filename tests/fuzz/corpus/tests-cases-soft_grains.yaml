# Grains far too soft for their weight (tests/test_faults.c): columns of
# 2 mm glass beads (m = 1.05e-5 kg) with k_n = 0.5 N/m dropped onto a floor.
# One bead resting on the floor overlaps m g / k_n = 0.2 of its radius, the
# bottom of a column of nine 1.8, and the first impact (0.3-0.6 m/s) drives
# v sqrt(m/k) = 1.4-2.8 mm into the contact: far beyond grains.max_overlap
# (0.5 of the smaller radius by default) within the first fall.
name: soft-grains
gravity: [0, 0, -9.81]

walls:
  - name: box
    shape:
      box: {min: [0, 0, 0], max: [0.006, 0.006, 0.03]}

grains:
  materials:
    - name: glass
      density: 2500
      stiffness: 0.5         # N/m: absurdly soft
      restitution: 0.5
  regions:
    - shape:
        box: {min: [0, 0, 0.002], max: [0.006, 0.006, 0.025]}
      diameter: 0.002
      spacing: 0.0025
      jitter: 0

time:
  end: 0.5

output:
  interval: 0.01
