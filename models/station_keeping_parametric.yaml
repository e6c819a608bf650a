name: station_keeping_parametric
title: Station keeping of a Dubins vehicle, its threshold and epsilons as parameters
constants:
  r: sqrt(2)                  # cos(pi/4) = r/2: the regions' angles stay where they are
  s: {parameter: "0 < s & s < 2"}       # the switching threshold of 2*g <= s (the paper: sqrt(2))
  e1: {parameter: "0 < e1"}             # the epsilons of the three SP-exit lemmas
  e2: {parameter: "0 < e2"}
  e3: {parameter: "0 < e3"}
variables:
  d: {}
  phi: {range: "[0, 2*pi)"}
  g: {abstracts: cos(phi)}
  h: {abstracts: sin(phi)}
  e: {abstracts: 1/d}
coherence: g^2 + h^2 = 1 & e*d = 1 & d > 0
dynamics:
  g: -(h*e + u)*h
  h: (h*e + u)*g
  e: g*e^2
  d: -g
  phi: h*e + u
modes:
  turn:
    control: {u: 1}
    domain: d > 0 & 2*g <= s
  proportional:
    control: {u: -h}
    domain: d > 0 & 2*g >= s
safety:
  station_keeping:
    init: d^2 + 2*d*h <= 0
    invariant: d^2 + 2*d*h <= 0
    post: d^2 + 2*d*h <= 0
reachability:
  generic: 0 < phi & phi < 2*pi
  regions:
    R1: 0 < phi & phi < pi/4 & d > 0
    R2: pi/4 <= phi & phi < 7*pi/4 & d > 0 & d^2 + 2*d*h > 0
    R3: 7*pi/4 <= phi & phi < 2*pi & d > 0 & d^2 + 2*d*h > 0
    R4: d^2 + 2*d*h <= 0
  lemmas:
    reach1: {mode: proportional, from: s < 2*g & h > 0, to: 2*g = s & 2*h = s, progress: d, epsilon: e1}
    reach2: {mode: turn, from: 2*g <= s & d^2 + 2*d*h > 0, to: 2*g = s & h < 0 & d^2 + 2*d*h > 0, progress: 7*pi/4 - phi, epsilon: e2}
    reach3: {mode: proportional, from: s <= 2*g & h < 0 & d^2 + 2*d*h > 0, to: d^2 + 2*d*h <= 0, progress: d, epsilon: e3}
  chain:
    - {region: R1, lemma: reach1, next: R2}
    - {region: R2, lemma: reach2, next: R3}
    - {region: R3, lemma: reach3, next: R4}
  goal: R4
