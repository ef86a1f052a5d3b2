# The ring3 scenario of tutorial 2 (t2_own_scenario.py), shared by tutorials 3-5.
name: ring3
description: Three followers on a directed ring, two constant leaders.
n_state: 2
order: 0.9
leaders:
  - {name: L1, dynamics: ["0", "0"], initial: [1.0, 1.0]}
  - {name: L2, dynamics: ["0", "0"], initial: [-1.0, 0.5]}
followers:
  - name: F1
    A: [[-1, 0.5], [0, -2]]
    g_delayed: ["sin(s1)", "0"]
    delay: "0.1"
    g_distributed: ["0", "tanh(s2)"]
    window: "0.2"
    initial: [3.0, -2.0]
    faults: [{start: 1.0, end: 1.5, effectiveness: 0.6, bias: 0.1}]
  - name: F2
    A: [[-1, 0.5], [0, -2]]
    g_delayed: ["0", "cos(s2)"]
    delay: "0.1"
    g_distributed: ["0", "0"]
    window: "0.2"
    initial: [-2.0, 2.0]
  - name: F3
    A: [[-1.5, 0], [0.3, -1]]
    g_delayed: ["0", "0"]
    delay: "0.05"
    g_distributed: ["sin(s1)", "0"]
    window: "0.1"
    initial: [0.0, 4.0]
topology:
  edges:
    - {source: L1, target: F1}
    - {source: F1, target: F2}
    - {source: F2, target: F3}
    - {source: F3, target: F1}
    - {source: L2, target: F3}
simulation: {t_end: 3, step: 0.002}
fuzzy:
  sets:
    - - {center: -1, lower_spread: 2, upper_spread: 3}
      - {center: 1, lower_spread: 2, upper_spread: 3}
    - - {center: -1, lower_spread: 2, upper_spread: 3}
      - {center: 1, lower_spread: 2, upper_spread: 3}
controller:
  gamma1: 1
  gamma2: 1
  gamma3: 50
  gamma4: 50
  gamma5: 50
  gamma6: 50
  gamma7: 50
  gamma8: 50
