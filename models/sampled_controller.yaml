name: sampled_controller
title: A sampled-data controller keeps x in [-1, 1]
description: >
  The plant x' = u is driven by a control u that is computed only at the sampling instants:
  every T seconds (the timer t reaches T) the controller reads x, stores it in xs and sets
  u := -k*x; in between u is held.  Between two samples x = xs*(1 - k*t), so with
  0 < k*T <= 2 the state never grows: |x| <= |xs| <= 1.
constants:
  T: 1
  k: {parameter: 0 < k & k <= 2}
variables:
  x: {description: the plant's state}
  t: {description: the time since the last sample}
  u: {discrete: true, description: "the control, held between samples"}
  xs: {discrete: true, description: the value of x at the last sample}
dynamics:
  x: u
  t: 1
modes:
  hold:
    domain: t <= T
    transitions:
      - to: hold
        guard: t = T
        reset: {t: 0, u: -k*x, xs: x}
initial_mode: hold
safety:
  bounded:
    init: x^2 <= 1 & t = 0 & xs = x & u = -k*x
    invariant: u = -k*xs & x = xs + u*t & 0 <= t & t <= T & xs^2 <= 1
    post: x^2 <= 1
# Optional: simulation (floats; never a proof), with a gain inside its assumption.
simulation:
  constants: {k: 3/2}
  from: x=1, t=0, u=-3/2, xs=1
  until: 5
