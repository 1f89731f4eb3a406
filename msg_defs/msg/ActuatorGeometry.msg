# Retraction actuator geometry of the main landing gear (paper Table 1: a, b, psi_d).
#
# The actuator runs from the strut attachment P = b * e_s (on the strut centreline, b measured
# from the pivot O) to the airframe attachment Q = (0, c, -a) in the global frame, with
# c = (a + b) * tan(psi_d).
#
# In requests (SolveEquilibrium, Sweep goals) a field left at 0 means "use the model default":
# every valid value is strictly positive, so 0 is never a real geometry. In reports
# (GearParameters) every field holds the value that was used.

float64 a      # vertical distance from the pivot O to the airframe attachment Q [m], > 0
float64 b      # moment arm along the strut from O to the strut attachment P [m], > 0
float64 psi_d  # actuator angle to the strut when deployed (theta1 = pi/2) [rad], in (0, pi/2)
