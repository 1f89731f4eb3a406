# One constraint of an actuator design problem at a design (SI; the *_deg bounds in degrees, as
# `mlg design --json` names them).

string name     # e.g. "stroke", "retracted_length - stroke", "efficiency", "c_max", "psi_d_deg_min"
float64 value   # the constrained quantity at the design
float64 bound   # its bound
string sense    # "<=" or ">="
bool active     # the slack is below 1e-6 of the constraint's scale
