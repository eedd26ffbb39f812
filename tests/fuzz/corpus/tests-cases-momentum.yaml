# Two blocks of liquid colliding far from every wall, without gravity: total
# momentum must stay constant to round-off (pair forces are antisymmetric).
name: momentum
gravity: [0, 0, 0]
walls:
  - name: far-box
    shape:
      box: {min: [-0.2, -0.2, -0.2], max: [0.2, 0.2, 0.2]}
fluid:
  density: 1000
  viscosity: 1.0e-3
  dx: 0.005
  sound_speed: 20
  gamma_grid_dx: -1      # flat walls far away: the table is exact, no grid needed
  artificial_viscosity: 0.1
  regions:
    - shape: {box: {min: [-0.04, -0.02, -0.02], max: [0.0, 0.02, 0.02]}}
      velocity: [1.0, 0.3, 0.0]
    - shape: {box: {min: [0.0, -0.02, -0.02], max: [0.04, 0.02, 0.02]}}
      velocity: [-1.5, 0.0, 0.2]
time:
  end: 1.0
output:
  interval: 1.0
