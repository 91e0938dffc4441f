"""Path following (Rezende vector field + feedforward/PID velocity tracking) and thrust allocation
for four tilted thrusters.
"""
