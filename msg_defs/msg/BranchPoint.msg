# One point of a continuation branch (a retraction run), as streamed while a sweep runs.
#
# A family sweep (psi_d or b) runs one branch per family member; parameter_name and
# parameter_value say which member this point belongs to.

builtin_interfaces/Time stamp  # wall-clock time the point was computed
string run_id                  # identifier of the branch this point belongs to
uint32 index                   # step index along the branch, 0 at the start point

string parameter_name    # family parameter: "psi_d" or "b"; empty for a single branch
float64 parameter_value  # value of the family parameter [rad for psi_d, m for b]

float64 theta1           # strut angle [rad]: pi/2 deployed, 0 retracted
float64 actuator_force   # actuator force [N], tension > 0
float64 actuator_length  # actuator length [m]
float64 unlock_force     # unlock force on link 4 at D [N]

GearState state  # the full equilibrium at this point
