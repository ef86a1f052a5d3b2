# The example of section 5 of Hu & Niazi, exactly as printed, with every gap filled by a
# default; "gap N" cites the numbered list "Gaps in the paper and the defaults used" in
# docs/scenario-format.md. Lines marked "default:" are not in the paper; each says why.
# Copy this file (`fodesign scenario show paper > my.yaml`) and edit it to make a new design.
name: paper
description: >-
  Section 5 example: two fractional Lorenz leaders, five followers with mixed time-varying
  delays, unknown nonlinearities, uncertainties and an actuator fault on [20, 40] s.
n_state: 3
order: 0.85            # leaders' order (40); default: followers, observers, adaptive laws too (gap 7)
parameters:            # Lorenz constants of (40)
  sigma: 10
  rho: 28
  b: 2.6666666666666665
leaders:
  - name: L6
    dynamics: ["sigma*(v2 - v1)", "rho*v1 - v2 - v1*v3", "v1*v2 - b*v3"]
    initial: [1.0, 1.0, 1.0]     # default: not given (gap 10); the classic Lorenz start
  - name: L7
    dynamics: ["sigma*(v2 - v1)", "rho*v1 - v2 - v1*v3", "v1*v2 - b*v3"]
    initial: [-2.0, 3.0, 10.0]   # default: not given; distinct from L6 so the hull is not a point
followers:
  # A_i, g_i1 (delayed), g_i2 (distributed-delay integrand), g_i3, Delta_i and the delays are as
  # printed. g_i3 = [s^2, 0, 0] read as [s_i1^2, 0, 0] (gap 12).
  # default (gap 11): u^F = 0.55 u + 0.1*i on 20 <= t <= 40 s, u otherwise.
  # default (gap 10): observers start at 0; initial states not given, chosen distinct and
  # with s_43 > -1 so that log(1 + s_43) of g_41 is defined at t = 0.
  - name: F1
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["sin(s1)", "s2", "s3**2"]
    delay: "0.5*sin(t)**2"
    g_distributed: ["exp(-s1)", "cos(s2)", "s3"]
    window: "0.3*cos(t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["tanh(s1) + cos(2*t)", "tanh(s2) + sin(2*t)", "tanh(s3)"]
    initial: [2.0, -1.0, 5.0]
    faults: [{start: 20, end: 40, effectiveness: 0.55, bias: 0.1}]
  - name: F2
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["cos(s1)", "s2", "s3"]
    delay: "0.4*cos(t)**2"
    g_distributed: ["s1**2", "exp(-s2)", "sin(s3)"]
    window: "0.5*sin(t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["6*sin(3*s1)", "6*sin(3*s2)", "6*sin(3*s3)"]
    initial: [-3.0, 2.0, 10.0]
    faults: [{start: 20, end: 40, effectiveness: 0.55, bias: 0.2}]
  - name: F3
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["s1", "sin(s2)", "s3"]
    delay: "0.3*exp(-t)"
    g_distributed: ["exp(-s1)", "s2", "cos(s3)"]
    window: "0.2*sin(t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["0.7*sin(2.5*s1) + 0.2", "0.7*sin(2.5*s2) - 0.3", "0.7*sin(2.5*s3) + 0.02"]
    initial: [1.0, 4.0, 15.0]
    faults: [{start: 20, end: 40, effectiveness: 0.55, bias: 0.3}]
  - name: F4
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["s1**2 - d", "sin(s2)", "log(1 + s3)"]   # d is the current delay d_4(t)
    delay: "0.3*cos(t)**2"
    g_distributed: ["exp(s1)", "s2", "cos(s3)"]
    window: "0.2*exp(-t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["cos(s1)**3", "cos(s2)**3", "cos(s3)**3"]
    initial: [0.5, -0.5, 0.5]
    faults: [{start: 20, end: 40, effectiveness: 0.55, bias: 0.4}]
  - name: F5
    A: [[0, -1, 0], [1, 1, 0], [0, 0, -5]]
    g_delayed: ["sin(s1)", "s2", "cos(s3)"]
    delay: "0.2*sin(t)**2"
    g_distributed: ["s1**3", "exp(-s2)", "s3"]
    window: "0.4*exp(-t)"
    g_unknown: ["s1**2", "0", "0"]
    uncertainty: ["cos(3*s1)*sin(s1)", "cos(3*s2)*sin(s2)", "cos(3*s3)*sin(s3)"]
    initial: [-2.0, -3.0, 8.0]
    faults: [{start: 20, end: 40, effectiveness: 0.55, bias: 0.5}]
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
  gamma3: 1.0          # N-hat rate (15)
  gamma4: 1.0          # M-hat rate (15)
  gamma5: 1.0          # Xi-lower rate (15)
  gamma6: 1.0          # Xi-upper rate (15)
  gamma7: 1.0          # beta-hat rate (15)
  gamma8: 1.0          # mu-hat rate (15)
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
  sign_k: 10           # default: k not given (gap 8)
  projection_bound: 10     # default: xi_M of (17), not given
  projection_tolerance: 0.1  # default: epsilon_xi of (17), not given
  leakage: 0           # sigma-modification off: not in the paper
  initial: {beta: 0, mu: 0, n_hat: 0, m_hat: 0, xi: 0}   # default: adaptive states from 0 (gap 10)
bounds:
  state_box: [-65, 65]   # the region on which the paper claims rho1 ~ 122.4, rho2 ~ 148.7 (Table 2)
simulation:
  t_end: 50            # default: covers the fault window [20, 40] s and its recovery (gap 10)
  step: 0.001          # default: not given; 1 ms keeps gain*h^alpha well below 1 for explicit ABM
  method: pece
  correctors: 1
  # default: tau_1..tau_3 are negative half the time (gap 14); a window into the future is
  # not causal, so it is clipped to 0 there (the checker reports each violation).
  window_policy: clip
  blowup_bound: 1.0e8  # a state beyond this magnitude stops the run as a blow-up

report:
  companions: [repaired]  # the repaired example is checked and measured beside it
  # the fair comparison (tuned controllers, held-out seeds, ablations) runs where the proposed
  # law contains: this example blows up under every controller at its printed values (the
  # report's runs show it); moving is repaired with leaders that keep moving
  fair: [repaired, moving]
