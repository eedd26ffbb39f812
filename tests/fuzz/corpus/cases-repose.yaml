# Angle of repose by the lifted-cylinder method: glass beads settle inside a
# cylinder standing on a rough floor (a low column, height/radius ≈ 0.7); the
# cylinder goes at t = 0, the column's edge slumps, and the deposit keeps
# flanks at the angle of repose (for such low columns the collapse only
# reaches the edge: Lajeunesse, Mangeney-Castelnau & Vilotte 2004, Phys.
# Fluids 16, 2371). validation/repose.py fits the flanks of the final heap
# (solid.pvd). The beads' rolling friction stands in for their shape.
# Literature: glass beads 20–30° (Zhou, Xu, Yu & Zulli 2002, Powder Technol.
# 125, 45–54: experiment and DEM with rolling friction).
name: repose
gravity: [0, 0, -9.81]

walls:
  - name: floor
    shape:
      box: {min: [-0.08, -0.08, 0], max: [0.08, 0.08, 0.1]}
  - name: cylinder
    stage: settle              # lifted (removed) at t = 0
    shape:
      cylinder: {p0: [0, 0, -0.01], p1: [0, 0, 0.1], radius: 0.03}

grains:
  model: linear
  materials:
    - name: glass
      density: 2500
      restitution: 0.5
      friction: 0.4
      rolling_friction: 0.1
      stiffness: 1.0e4
      wall: {friction: 0.8, rolling_friction: 0.2}
  regions:
    - shape:
        cylinder: {p0: [0, 0, 0], p1: [0, 0, 0.024], radius: 0.03}
      material: glass
      diameter: 0.003
      jitter: 0.5

time:
  end: 0.6
  settle: 0.6
  settle_speed: 0.002

output:
  interval: 0.05
