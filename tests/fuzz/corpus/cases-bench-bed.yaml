# The peer benchmark of ../shared/peers/lammps/in.dem_settle, built the same
# way: 50 430 glass beads of 2 mm on a simple-cubic lattice of 2.4 mm, each
# displaced by up to ±0.2 mm per axis, settling onto a frictional floor in a
# box periodic in x and y. gran/hooke/history: k_n = 1e4 N/m, k_t = 2/7 k_n,
# e = 0.9, μ = 0.5, dt = 4 μs. bench/dem-vs-lammps.sh runs both.
name: bench-bed
gravity: [0, 0, -9.81]
domain:
  min: [0, 0, 0]
  max: [0.1, 0.1, 0.2]
  periodic: [x, y]

walls:
  - name: floor
    shape:
      plane: {point: [0, 0, 0], normal: [0, 0, 1]}

grains:
  model: linear
  dt_factor: 0.06            # dt = t_c/17 would be 4.3 μs: dt_max below caps it at LAMMPS' 4 μs
  skin: 0.0004               # m, as LAMMPS' `neighbor 0.0004 bin`
  materials:
    - name: glass
      density: 2500
      restitution: 0.9
      friction: 0.5
      stiffness: 1.0e4
      stiffness_ratio: 0.2857142857142857
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.0984, 0.0984, 0.072]}
      material: glass
      diameter: 0.002
      spacing: 0.0024
      jitter: 1.0            # of the free gap (2.4 - 2)/2 mm: ±0.2 mm as in LAMMPS

time:
  end: 0.14                  # 35 000 steps: pour (30 000, as run.sh) then the dense bed
  dt_max: 4.0e-6

output:
  interval: 0.02
  vtk: false
