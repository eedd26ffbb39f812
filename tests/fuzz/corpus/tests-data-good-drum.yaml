# A drum along y with averaging probes: a grid with its analysis, and lines
# (a tube and a slab). Point probes sit beside them unchanged.
name: drum
walls:
  - name: drum
    shape:
      cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
grains:
  materials:
    - name: glass
      density: 2500
  regions:
    - shape:
        box: {min: [-0.05, 0, -0.05], max: [0.05, 0.03, 0]}
      diameter: 0.002
time:
  end: 10
output:
  interval: 0.1
probes:
  - name: p_centre
    point: [0, 0.015, 0]
  - name: drum
    grid: {min: [-0.05, 0.0, -0.05], max: [0.05, 0.03, 0.05], cells: [50, 1, 50]}
    average: {start: 4.0, end: 8.0, every: 0.01}
    analysis: {centre: [0, 0.015, 0], axis: [0, 1, 0], radius: 0.05}
  - name: centre_line
    line: {from: [0, 0.015, 0.05], to: [0, 0.015, -0.05], points: 50, width: 0.004}
    average: {end: 8.0}
  - name: slab
    line: {from: [-0.05, 0.015, 0], to: [0.05, 0.015, 0], points: 25, width: 0.004, across: [0, 1, 0], thickness: 0.03}
    average: {start: 1, end: 2, every: 0.5}
