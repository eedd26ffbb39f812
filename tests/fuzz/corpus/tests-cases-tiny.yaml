# The smallest coupled case that still goes through every stage of a run:
# 324 liquid particles and 9 grains in a closed 5 cm tank with gravity, the
# walls near enough for γ, its grid and the wall guard to act, a few steps
# with outputs (VTK, diagnostics, a probe). tests/CMakeLists.txt runs it under
# valgrind (test valgrind_tiny); keep it tiny: valgrind is ~50x slower.
name: tiny
walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.05, 0.05, 0.05]}
      side: inside

fluid:
  density: 1000
  dx: 0.005
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.045, 0.045, 0.02]}

grains:
  materials:
    - name: glass
      density: 2500
  regions:
    - shape:
        box: {min: [0.01, 0.01, 0.025], max: [0.04, 0.04, 0.04]}
      material: glass
      diameter: 0.004
      spacing: 0.009

time:
  end: 0.004
  max_steps: 8

output:
  interval: 0.002

probes:
  - name: bottom
    point: [0.025, 0.025, 0.005]
    quantity: pressure
