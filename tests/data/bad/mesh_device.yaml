# A device as the mesh file: reading /dev/zero never ended (the loader
# grew its buffer until out of memory). Refused: not a regular file.
walls:
  - shape:
      mesh: {file: /dev/zero}
time: {end: 1}
output: {interval: 0.1}
