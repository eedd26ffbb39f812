# The paper's rotating cylindrical tank (method.md §8B): a horizontal drum
# of inner diameter 0.10 m and axial length 0.03 m (both end walls turn with it),
# glass beads of 3 mm filling about 30 % of its volume as a settled bed, turning
# at 0.5 rev/s (Froude number Ω²R/g = 0.050) after a 0.25 s spin-up. Four
# revolutions; the last two are averaged on a 2.5 mm grid across the drum's axis.
# Water fills the drum to about 60 % of its volume (its free surface at z = 8 mm),
# placed after the bed settled dry, with masses from the bed's voidage, and
# settled around it for 0.2 s. cases/rotating-tank-dry.yaml is the same drum dry.
#   demsph run cases/rotating-tank.yaml -o out/rotating-tank
#   python3 validation/rotating_tank.py out/rotating-tank-dry out/rotating-tank
name: rotating-tank
gravity: [0, 0, -9.81]

walls:
  # the drum's mantle (longer than the drum: the end walls close it) and its
  # two end walls (the faces y = 0 and y = 0.03 of a slab), turning together;
  # the mantle is rough (the materials' wall values: the bed turns with it),
  # the end walls smooth as a lab drum's glass or perspex discs
  - name: drum
    shape:
      cylinder: {p0: [0, -0.005, 0], p1: [0, 0.035, 0], radius: 0.05}
    motion:
      centre: [0, 0, 0]
      axis: [0, -1, 0]              # the bed's surface rises towards +x
      angular_velocity: 3.14159265358979   # 0.5 rev/s
      spin_up: 0.25
  - name: ends
    shape:
      box: {min: [-0.06, 0, -0.06], max: [0.06, 0.03, 0.06]}
    motion:                         # the drum's (the study sets both speeds)
      centre: [0, 0, 0]
      axis: [0, -1, 0]
      angular_velocity: 3.14159265358979
      spin_up: 0.25
    contact: {friction: 0.2, rolling_friction: 0}   # glass on glass or perspex, smooth

grains:
  model: linear
  materials:
    - name: glass
      density: 2500
      restitution: 0.5
      friction: 0.4
      rolling_friction: 0.1
      stiffness: 1.0e3              # soft, as Sakai's group uses for mm beads (method.md §6)
      wall: {friction: 0.8, rolling_friction: 0.2}   # a rough drum: the bed turns with it
  regions:
    - shape:
        intersection:
          - cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
          - box: {min: [-0.06, -0.01, -0.06], max: [0.06, 0.04, 0.015]}
      material: glass
      diameter: 0.003
      fill: random
      count: 3000                   # 4.2e-5 m³ of glass: a bed of ~30 % of the drum at packing 0.6
      seed: 7

fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.003
  sound_speed: 10                 # 10 × √(g H): 1 % compression at the drum's bottom; 60 × Ω R
  regions:
    - shape:
        intersection:
          - cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
          - box: {min: [-0.06, -0.01, -0.06], max: [0.06, 0.04, 0.008]}

coupling:
  drag: gidaspow

time:
  end: 8.0
  settle: 1.0
  settle_speed: 0.005
  settle_liquid: 0.5         # s: 0.2 left the liquid 7.9 % of g from rest (run.log), 0.5 3.7 %

output:
  interval: 0.1

probes:
  - name: drum
    grid: {min: [-0.05, 0, -0.05], max: [0.05, 0.03, 0.05], cells: [40, 1, 40]}
    average: {start: 4.0, end: 8.0, every: 0.005}
    analysis: {centre: [0, 0.015, 0], axis: [0, 1, 0], radius: 0.05}
