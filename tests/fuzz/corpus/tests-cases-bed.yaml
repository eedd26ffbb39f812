# A small bed for the tests: ~600 glass beads (d = 3 mm) poured on a lattice
# into a box with a gate, settled, then the gate goes (test_grains_run.c).
name: test-bed
gravity: [0, 0, -9.81]
walls:
  - name: box
    shape:
      box: {min: [0, 0, 0], max: [0.08, 0.02, 0.06]}
  - name: gate
    stage: settle
    shape:
      plane: {point: [0.025, 0, 0], normal: [-1, 0, 0]}
grains:
  materials:
    - name: glass
      density: 2500
      restitution: 0.5
      friction: 0.4
      rolling_friction: 0.05
      stiffness: 5.0e3
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.025, 0.02, 0.05]}
      material: glass
      diameter: 0.003
time:
  end: 0.1
  settle: 0.8
  settle_speed: 2.0e-4
output:
  interval: 0.05
  front: +x
