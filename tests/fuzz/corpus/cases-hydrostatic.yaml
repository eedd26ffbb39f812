# Water at rest in a closed box: the hydrostatic test of the wall model.
# Expected: p = ρ0 g (H − z) below the free surface, no motion, no wall clamps.
name: hydrostatic
gravity: [0, 0, -9.81]

walls:
  - name: tank
    shape:
      box: {min: [0, 0, 0], max: [0.1, 0.1, 0.15]}

fluid:
  density: 1000          # kg/m^3
  viscosity: 1.0e-3      # Pa s
  dx: 0.005              # m (20 x 20 x 20 particles)
  artificial_viscosity: 0.02
  regions:
    - shape:
        box: {min: [0, 0, 0], max: [0.1, 0.1, 0.1]}   # H = 0.1 m

time:
  end: 1.0
  settle: 0.3            # s before t = 0: the lattice relaxes to its walls' discrete equilibrium

output:
  interval: 0.05

probes:
  - name: p_z010
    point: [0.05, 0.05, 0.010]
    quantity: pressure
  - name: p_z050
    point: [0.05, 0.05, 0.050]
    quantity: pressure
