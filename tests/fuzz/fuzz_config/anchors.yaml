base: &b {x: 1, y: -2}
other: *b
big: 9223372036854775807
neg: -.inf
n: .nan
s: 'text'
