# One actuator design and its enveloping metrics (those of the load case with the largest peak),
# as in `mlg design --json`'s optimum / baseline. SI units, radians.

float64 a            # actuator: vertical offset of the airframe attachment Q [m]
float64 b            # actuator: moment arm of P along the strut [m]
float64 psi_d        # actuator: deployed angle to the strut [rad]

float64 peak_force   # enveloping peak actuator force [N]
uint8 peak_kind      # one of mlg_msgs/BranchSummary PEAK_*; 0 is unset
float64 peak_theta1  # strut angle at the peak [rad]
float64 stroke       # actuator stroke over the range [m]
float64 efficiency   # work / (peak_force * stroke) of the enveloping case [1]
float64 work         # actuator work of the enveloping case [J]
string case_name     # the enveloping load case

string[] variable_names    # the design variables (a, b, psi_d, hardpoints such as A_Y, stay2.B_s)
float64[] variable_values  # their values, same order [SI: m, rad for psi_d]
