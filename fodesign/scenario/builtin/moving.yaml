# The `repaired` example (repaired.yaml) with leaders that never stop (issue 13): the hull
# Co{v6, v7} keeps moving over the whole horizon, so containment means tracking. Followers,
# delays, uncertainties, fuzzy sets, topology and controller gains are repaired's; only the
# leaders, the horizon and the fault window differ, each change under a "# repaired:" marker
# (listed against `repaired` by the report, report.derived_from). The comments that explain
# repaired's own changes against `paper` are in repaired.yaml and not repeated here.
# Numbers: fodesign simulate moving [--no-faults] [--t-end 10]; fodesign.metrics.leader_speed.
# repaired: name: a new built-in scenario: `repaired` with moving leaders.
name: moving
# repaired: description: says what differs from `repaired`.
description: >-
  Section 5 example repaired (as `repaired`) with moving leaders: L6 and L7 keep the segment
  C+ C- of `repaired` (length 2.40) but translate it on a circle of radius 2 perpendicular to
  it, at 0.2 rad/s (hull speed about 0.4 per s); 30 s horizon, actuator fault on [12, 22] s.
n_state: 3
order: 0.85            # leaders' order (40); default: followers, observers, adaptive laws too (gap 7)
# repaired: parameters: the Lorenz constants and scale of (40) go with the Lorenz leaders; the
#   moving leaders need the angular rate omega (rad/s) and the height z0 of repaired's hull
#   (z of C+- = 0.1 (rho - 1) = 2.7).
parameters:
  omega: 0.2
  z0: 2.7
leaders:
  # Both leaders: D^0.85 y = omega^0.85 R(0.85 pi/2) y for y = ((v1 - v2)/sqrt(2), v3 - z0),
  # the offset from the segment's line, and (v1 + v2)/sqrt(2) constant. R(theta) is the
  # rotation by theta = 0.85 pi/2, the argument at which D^0.85 y = lambda y neither decays
  # nor grows: y(t) = E_0.85(lambda t^0.85) y(0) ~ (1/0.85) exp(i omega t) y(0) plus a tail
  # that decays like t^-0.85, a circle of radius |y(0)|/0.85 at rate omega (the 0.85 in the
  # dynamics must be the leaders' order). The segment translates rigidly, perpendicular to
  # itself; measured (leader_speed, T = 30 s): radius 1.70 at t = 0, 1.94..2.10 after 5 s,
  # hull speed 0.387..0.403 on [5, 30] s (mean 0.399 = omega * 2), 0.387..0.396 on [5, 10] s.
  - name: L6
    # repaired: leaders[0].dynamics: the moving leader above, not the Lorenz system (40): at
    #   order 0.85 the Lorenz leaders settle at C+- (repaired's hull speed at most 0.0010 on
    #   [5, 10] s), so repaired never tests a moving hull. Radius 2 at 0.2 rad/s, chosen on
    #   the proposed controller (T = 30 s, no faults): worst-follower error back in the 0.05
    #   band for good at 8.12 s, RMSE after 5 s 0.0256; at 0.25 rad/s it leaves the band
    #   again (0.058 at t = 27 s); radius 1 at 0.25 rad/s settles at 4.94 s (speed 0.25).
    dynamics:
      - "omega**0.85*(cos(0.85*pi/2)*(v1 - v2)/2 - sin(0.85*pi/2)*(v3 - z0)/sqrt(2))"
      - "-omega**0.85*(cos(0.85*pi/2)*(v1 - v2)/2 - sin(0.85*pi/2)*(v3 - z0)/sqrt(2))"
      - "omega**0.85*(sin(0.85*pi/2)*(v1 - v2)/sqrt(2) + cos(0.85*pi/2)*(v3 - z0))"
    # repaired: leaders[0].initial: repaired's end point C+ = (0.8485, 0.8485, 2.7) moved by
    #   y(0) = (0.85 * 2, 0), so that the circle has radius 2: v = C+ + 1.7 (1, -1, 0)/sqrt(2).
    initial: [2.0506096654409878, -0.3535533905932736, 2.7]
  - name: L7
    # repaired: leaders[1].dynamics: the same moving leader as L6 (the hull translates).
    dynamics:
      - "omega**0.85*(cos(0.85*pi/2)*(v1 - v2)/2 - sin(0.85*pi/2)*(v3 - z0)/sqrt(2))"
      - "-omega**0.85*(cos(0.85*pi/2)*(v1 - v2)/2 - sin(0.85*pi/2)*(v3 - z0)/sqrt(2))"
      - "omega**0.85*(sin(0.85*pi/2)*(v1 - v2)/sqrt(2) + cos(0.85*pi/2)*(v3 - z0))"
    # repaired: leaders[1].initial: C- = (-0.8485, -0.8485, 2.7) moved by the same
    #   1.7 (1, -1, 0)/sqrt(2) as L6, so the segment keeps its length 2.40.
    initial: [0.3535533905932736, -2.0506096654409878, 2.7]
followers:
  # A_i, g_i1 (delayed), g_i2 (distributed-delay integrand), g_i3, Delta_i and the delays are as
  # printed. g_i3 = [s^2, 0, 0] read as [s_i1^2, 0, 0] (gap 12).
  # default (gap 11): u^F = 0.55 u + 0.1*i on the fault window, u otherwise.
  # default (gap 10): observers start at 0; initial states not given, chosen distinct and
  # with s_43 > -1 so that log(1 + s_43) of g_41 is defined at t = 0.
  - name: F1
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["sin(s1)", "s2", "s3**2"]
    delay: "0.5*sin(t)**2"
    g_distributed: ["exp(-s1)", "cos(s2)", "s3"]
    window: "abs(0.3*cos(t))"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["tanh(s1) + cos(2*t)", "tanh(s2) + sin(2*t)", "tanh(s3)"]
    initial: [2.0, -1.0, 5.0]
    # repaired: followers[0].faults, followers[1].faults, followers[2].faults,
    #   followers[3].faults, followers[4].faults: repaired's fault on [12, 22] s, not [20, 40]
    #   s, inside the 30 s horizon and after 10 s, so runs of T = 10 s are fault-free
    #   (a window starting at 10 s would act on their last step).
    faults: [{start: 12, end: 22, effectiveness: 0.55, bias: 0.1}]
  - name: F2
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["cos(s1)", "s2", "s3"]
    delay: "0.4*cos(t)**2"
    g_distributed: ["s1**2", "exp(-s2)", "sin(s3)"]
    window: "abs(0.5*sin(t))"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["6*sin(3*s1)", "6*sin(3*s2)", "6*sin(3*s3)"]
    initial: [-3.0, 2.0, 10.0]
    faults: [{start: 12, end: 22, effectiveness: 0.55, bias: 0.2}]
  - name: F3
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["s1", "sin(s2)", "s3"]
    delay: "0.3*exp(-t)"
    g_distributed: ["exp(-s1)", "s2", "cos(s3)"]
    window: "abs(0.2*sin(t))"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["0.7*sin(2.5*s1) + 0.2", "0.7*sin(2.5*s2) - 0.3", "0.7*sin(2.5*s3) + 0.02"]
    initial: [1.0, 4.0, 15.0]
    faults: [{start: 12, end: 22, effectiveness: 0.55, bias: 0.3}]
  - name: F4
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["s1**2 - d", "sin(s2)", "log(1 + abs(s3))"]   # d is the current delay d_4(t)
    delay: "0.3*cos(t)**2"
    g_distributed: ["exp(s1)", "s2", "cos(s3)"]
    window: "0.2*exp(-t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["cos(s1)**3", "cos(s2)**3", "cos(s3)**3"]
    initial: [0.5, -0.5, 0.5]
    faults: [{start: 12, end: 22, effectiveness: 0.55, bias: 0.4}]
  - name: F5
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["sin(s1)", "s2", "cos(s3)"]
    delay: "0.2*sin(t)**2"
    g_distributed: ["s1**3", "exp(-s2)", "s3"]
    window: "0.4*exp(-t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["cos(3*s1)*sin(s1)", "cos(3*s2)*sin(s2)", "cos(3*s3)*sin(s3)"]
    initial: [-2.0, -3.0, 8.0]
    faults: [{start: 12, end: 22, effectiveness: 0.55, bias: 0.5}]
topology:
  # The printed Laplacian is 8x7; this is the intended 7x7 (gap 1): an edge
  # source -> target means the target receives from the source, weight a_target,source.
  edges:
    - {source: F3, target: F1}
    - {source: L6, target: F1}
    - {source: F1, target: F2}
    - {source: F5, target: F3}
    - {source: F2, target: F4}
    - {source: F4, target: F5}
    - {source: L7, target: F5}
fuzzy:
  rule_base: paired    # default: rule j uses set j of every component (gap 5)
  q: 0.5               # default: type-reduction factor of (1), not given
  # Section 5.1: centre -a of (10) (Table 2 lists a as the centre; both mean -0.3 etc.,
  # gap 6); lower sets use the smaller spread, upper sets the larger.
  sets:
    - - {center: -0.3, lower_spread: 10, upper_spread: 15}
      - {center: -0.4, lower_spread: 10, upper_spread: 16}
      - {center: -0.2, lower_spread: 11, upper_spread: 14}
      - {center: -0.1, lower_spread: 10, upper_spread: 13}
      - {center: -0.3, lower_spread: 11, upper_spread: 14}
    - - {center: -0.5, lower_spread: 12, upper_spread: 18}
      - {center: -0.6, lower_spread: 12, upper_spread: 17}
      - {center: -0.3, lower_spread: 13, upper_spread: 15}
      - {center: -0.4, lower_spread: 12, upper_spread: 16}
      - {center: -0.2, lower_spread: 13, upper_spread: 15}
    - - {center: -0.7, lower_spread: 14, upper_spread: 20}
      - {center: -0.8, lower_spread: 14, upper_spread: 21}
      - {center: -0.5, lower_spread: 12, upper_spread: 18}
      - {center: -0.6, lower_spread: 11, upper_spread: 19}
      - {center: -0.4, lower_spread: 12, upper_spread: 17}
controller:
  # default (gap 9): the paper gives no adaptation gains; unit gains are the neutral start.
  gamma3: 200.0          # N-hat rate (15); repaired's
  gamma4: 200.0          # M-hat rate (15); repaired's
  gamma5: 200.0          # Xi-lower rate (15); repaired's
  gamma6: 200.0          # Xi-upper rate (15); repaired's
  gamma7: 200.0          # beta-hat rate (15); repaired's
  gamma8: 200.0          # mu-hat rate (15); repaired's
  # default: gamma1, gamma2, kappa are analysis constants of (18)-(19) only; kappa = 2 with
  # gamma = 1 satisfies (19) with margin for the example's d-bar, tau-bar <= 0.5.
  gamma1: 1.0
  gamma2: 1.0
  kappa1: 2.0
  kappa2: 2.0
  kappa3: 2.0
  kappa4: 2.0
  kappa5: 2.0
  eps1: 0.1            # default: epsilon_1 of (18), not given
  eps2: 0.1            # default: epsilon_2 of (18), not given
  sign: tanh           # sgn replaced by tanh(k x) as in section 5.2
  # gamma3..gamma8 and sign_k: repaired's tuning (repaired.yaml, issue 11), not re-tuned here.
  sign_k: 10           # default: k not given (gap 8)
  projection_bound: 10     # default: xi_M of (17), not given
  projection_tolerance: 0.1  # default: epsilon_xi of (17), not given
  leakage: 0           # sigma-modification off: not in the paper
  initial: {beta: 0, mu: 0, n_hat: 0, m_hat: 0, xi: 0}   # default: adaptive states from 0 (gap 10)
bounds:
  state_box: [-65, 65]   # the region on which the paper claims rho1 ~ 122.4, rho2 ~ 148.7 (Table 2)
simulation:
  # repaired: simulation.t_end: 30 s, about one turn of the circle (2 pi/omega = 31.4 s),
  #   with the fault window [12, 22] s and 8 s of recovery.
  t_end: 30
  step: 0.001          # default: not given; 1 ms keeps gain*h^alpha well below 1 for explicit ABM
  method: pece
  correctors: 1
  window_policy: error
  blowup_bound: 1.0e8  # a state beyond this magnitude stops the run as a blow-up
report:
  # repaired: report.derived_from: its markers are listed against `repaired`.
  derived_from: repaired
