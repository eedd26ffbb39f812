# Dry collapse of a granular column in a channel (after Lajeunesse, Mangeney-
# Castelnau & Vilotte 2004 and Lube et al. 2005): glass beads (d = 3 mm)
# settle behind a gate into a column L0 = 0.05 m long and about H0 = 0.1 m
# high (aspect ratio a = H0/L0 ≈ 2); the gate goes at t = 0 and the column
# spreads along +x. diagnostics.csv: front_solid (run-out L_inf = front - L0)
# and height_solid (final height H_inf) against time.
name: granular-column
gravity: [0, 0, -9.81]

walls:
  - name: channel
    shape:
      box: {min: [0, 0, 0], max: [0.40, 0.03, 0.15]}
  - name: gate
    stage: settle            # exists during settling only: removed at release
    shape:
      plane: {point: [0.05, 0, 0], normal: [-1, 0, 0]}

grains:
  model: linear
  materials:
    - name: glass
      density: 2500
      restitution: 0.9
      friction: 0.3
      rolling_friction: 0.05
      stiffness: 1.0e4       # N/m (soft: t_c = 0.13 ms)
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.05, 0.03, 0.11]}
      material: glass
      diameter: 0.003
      jitter: 0.5

time:
  end: 0.8
  settle: 0.4                # s at most; ends when the bed is at rest
  settle_speed: 0.005

output:
  interval: 0.02
  front: +x
