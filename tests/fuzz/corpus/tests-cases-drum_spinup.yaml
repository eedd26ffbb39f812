# A closed drum full of a viscous liquid, without gravity, set turning at t = 0
# (tests/test_drum.c): the walls' no-slip shear spins the liquid up to solid-body
# rotation u = Ω × r. Viscous spin-up of a long cylinder: the slowest mode
# decays as exp(−j₁² ν t / R²), j₁ = 3.832 (Greenspan, The Theory of Rotating
# Fluids, 1968, §2.?; the Bessel-series solution of u_θ(r, t)), so with
# ν = 1e-3 m²/s and R = 0.03 m its time is 0.061 s and 0.6 s is ten of them.
name: drum-spinup
gravity: [0, 0, 0]

walls:
  - name: drum
    shape:
      cylinder: {p0: [0, 0, 0], p1: [0, 0.02, 0], radius: 0.03}
    motion:
      centre: [0, 0, 0]
      axis: [0, 1, 0]
      angular_velocity: 6.283185307179586   # 1 rev/s
      spin_up: 0.05

fluid:
  density: 1000
  viscosity: 1.0          # ν = 1e-3 m²/s
  dx: 0.002
  sound_speed: 4          # 20 × Ω R
  regions:
    - shape:
        cylinder: {p0: [0, -0.01, 0], p1: [0, 0.03, 0], radius: 0.04}

time:
  end: 0.6

output:
  interval: 0.1
  vtk: false
