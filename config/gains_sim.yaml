# Path follower with the thesis' SIMULATION gains (Table 5.1a; SPEC section 2).
# Use: path_follower --ros-args --params-file config/gains_sim.yaml
# Gains of eq. 3.3-3.10: eta m/s, k_f 1/m, k_p N/(m/s), k_i N/m, k_d N/(m/s^2),
# k_p_psi N m/rad, k_i_psi N m/(rad s), k_d_psi N m s/rad. Everything else (path shaping,
# speed schedule, rates) is the shipped tuning (config/follower.yaml, the node's defaults).
# This file is the one copy of the set: stack, tests and benches read it from here.
/**/path_follower:
  ros__parameters:
    eta: 0.5
    k_f: 8.0
    k_p: 20.0
    k_i: 0.0
    k_d: 0.0
    k_p_psi: 5.0
    k_i_psi: 0.0
    k_d_psi: 0.0
    drag_feedforward: 0.0      # the thesis controller has no drag feedforward
