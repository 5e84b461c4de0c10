a: 1
b: {c: [1, 2, 3], d: true, e: x}
list:
  - {a: 0.5}
  - {b: [[1, 2], [3, 4]]}
rate_hz: 1e3
m: {rows: 2, cols: 2, data: [1, 0, 0, 1]}
