# One glass bead on the bottom of a slowly turning drum, no liquid
# (tests/test_drum.c). The wall carries it up while static friction holds:
# with rolling locked by a large rolling friction (μ_r = 1 > μ_f) it sticks
# until tan θ = μ_f and slides back (Coulomb); with μ_r < μ_f it rolls back
# at tan θ = μ_r (constant-torque rolling resistance, M_r = μ_r r F_n).
name: drum-grain
gravity: [0, 0, -9.81]

walls:
  - name: drum
    shape:
      cylinder: {p0: [0, 0, 0], p1: [0, 0.012, 0], radius: 0.05}
    motion:
      axis: [0, 1, 0]
      angular_velocity: 0.5     # rad/s: Ω²R/g = 1.3e-3, the wall's motion is quasi-static
      spin_up: 0.1

grains:
  materials:
    - name: glass
      density: 2500
      restitution: 0.5
      friction: 0.3
      rolling_friction: 1.0
      stiffness: 1.0e3
  regions:
    - shape:
        sphere: {center: [0, 0.006, -0.047], radius: 0.002}
      material: glass
      diameter: 0.003
      fill: random
      count: 1

time:
  end: 1.5
  settle: 0.3

output:
  interval: 0.05
  vtk: false
