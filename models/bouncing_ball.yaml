name: bouncing_ball
title: A bouncing ball never rises above its initial height
description: >
  The ball falls under gravity g; at the ground (h = 0, moving down) it bounces back with
  its velocity reversed and damped by the coefficient of restitution c.  The energy
  2*g*h + v^2 never grows, so the ball never rises above the height H it is dropped from.
constants:
  g: {assume: g > 0}
  c: {assume: 0 <= c & c <= 1}
  H: {assume: H >= 0}
variables:
  h: {description: height above the ground}
  v: {description: vertical velocity}
dynamics:
  h: v
  v: -g
modes:
  fall:
    domain: h >= 0
    transitions:
      - to: fall
        guard: h = 0 & v <= 0
        reset: {v: -c*v}
initial_mode: fall
safety:
  below_start:
    init: h = H & v = 0
    invariant: 2*g*h <= 2*g*H - v^2 & h >= 0
    post: h <= H
# Optional: simulation (floats; never a proof). Values for the symbolic constants, each checked
# against its assumption; `skverify simulate models/bouncing_ball.yaml` bounces until the run
# turns Zeno.
simulation:
  constants: {g: 981/100, c: 4/5, H: 5}
  from: h=5, v=0
  until: 12
