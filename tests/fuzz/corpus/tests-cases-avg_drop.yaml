# A few grains dropped in a small box, for the averaging probes' hooks in a
# run (tests/test_avg.c): a window closed inside the run, one the run's end
# cuts short, one never reached.
name: avg-drop
walls:
  - name: box
    shape:
      box: {min: [0, 0, 0], max: [0.02, 0.01, 0.02]}
grains:
  materials:
    - name: glass
      density: 2500
      stiffness: 1.0e3
  regions:
    - shape:
        box: {min: [0, 0, 0.005], max: [0.02, 0.01, 0.015]}
      diameter: 0.002
      spacing: 0.0025
time:
  end: 0.04
output:
  interval: 0.01
  vtk: false
probes:
  - name: box
    grid: {min: [0, 0, 0], max: [0.02, 0.01, 0.02], cells: [4, 1, 4]}
    average: {start: 0.01, end: 0.03, every: 0.005}
    analysis: {centre: [0.01, 0.005, 0.01], axis: [0, 1, 0], radius: 0.01}
  - name: late
    line: {from: [0.01, 0.005, 0], to: [0.01, 0.005, 0.02], points: 8, width: 0.004}
    average: {start: 0.02, end: 0.5}
  - name: never
    grid: {min: [0, 0, 0], max: [0.02, 0.01, 0.02], cells: [2, 2, 2]}
    average: {start: 1, end: 2}
