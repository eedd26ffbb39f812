# Every level's alias doubles the shapes: 2^14 boxes. A 30-level version of
# this made the loader decode 2^30 shapes (a hang, then out of memory); now a
# case may hold at most 1000 shapes, an alias counting at every use.
walls:
  - shape: {union: [&a13 {union: [&a12 {union: [&a11 {union: [&a10 {union: [&a9 {union: [&a8 {union: [&a7 {union: [&a6 {union: [&a5 {union: [&a4 {union: [&a3 {union: [&a2 {union: [&a1 {union: [&a0 {box: {min: [0, 0, 0], max: [1, 1, 1]}}, *a0]}, *a1]}, *a2]}, *a3]}, *a4]}, *a5]}, *a6]}, *a7]}, *a8]}, *a9]}, *a10]}, *a11]}, *a12]}, *a13]}
time: {end: 1}
output: {interval: 0.1}
