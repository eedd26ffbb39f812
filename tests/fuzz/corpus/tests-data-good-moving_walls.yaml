# A turning drum and a lid lifted at a set speed (grains only: walls with
# different motions are fine for grains).
walls:
  - name: drum
    shape:
      cylinder: {p0: [0, 0, 0], p1: [0, 0.03, 0], radius: 0.05}
    motion:
      axis: [0, 1, 0]
      angular_velocity: 3.14159
      spin_up: 0.5
  - name: lid
    shape:
      plane: {point: [0, 0, 0.04], normal: [0, 0, -1]}
    motion:
      velocity: [0, 0, 0.1]
      start: 0.2
      end: 0.4
    contact: {friction: 0.1, rolling_friction: 0}   # a smooth lid beside a rough drum
grains:
  materials:
    - name: glass
      density: 2500
      friction: 0.4
      rolling_friction: 0.05
      wall: {friction: 0.8}
  regions:
    - shape:
        box: {min: [-0.02, 0, -0.04], max: [0.02, 0.03, 0]}
      diameter: 0.003
time:
  end: 1.0
output:
  interval: 0.1
