# A fold (limit point) of the actuator force along a branch or a fold curve: a local
# extremum of actuator_force with respect to theta1.
#
# A fold is first bracketed between two consecutive branch points (index_lo, index_hi;
# theta1_lo, theta1_hi) and then located; located is false if locating failed, in which case
# the values below are the best estimate from the bracket.

uint8 KIND_MAXIMUM=1  # interior local maximum of actuator_force ("the fold" of a branch)
uint8 KIND_MINIMUM=2  # local minimum of actuator_force
uint8 kind            # one of KIND_*; 0 is unset (invalid)

string run_id            # identifier of the branch the fold was found on
string parameter_name    # family parameter: "psi_d" or "b"; empty for a single branch
float64 parameter_value  # value of the family parameter [rad for psi_d, m for b]

float64 theta1           # strut angle at the fold [rad]
float64 actuator_force   # actuator force at the fold [N], tension > 0
float64 actuator_length  # actuator length at the fold [m]

# Bracket the fold was detected in
float64 theta1_lo  # lower strut angle of the bracket [rad]
float64 theta1_hi  # upper strut angle of the bracket [rad]
uint32 index_lo    # branch point index at one end of the bracket
uint32 index_hi    # branch point index at the other end (index_lo + 1 when first bracketed)

bool located  # true if the fold was located to tolerance inside the bracket
