# One sample of every turbine of a site that sent one (struct of arrays, one message per site
# per sample). Element i of every array belongs to turbine ids[i]; a turbine that sent nothing
# is not listed. Fields, order and units as in GasTurbineMeasurement.

std_msgs/Header header   # stamp = time the samples were taken; frame_id = site name
string[] ids             # turbine ids, unique within the site; every array below has one element per id
uint64[] sample          # each turbine's sample index since the start of its run (0-based)

float64[] av    # butterfly valve angle [rad]
float64[] ff    # fuel mass flow (governor control variable) [kg/s]
float64[] qoc   # compressor torque [N*m]
float64[] toc   # compressor outlet temperature [K]
float64[] pocc  # combustion chamber outlet pressure [Pa]
float64[] pccb  # combustion chamber back pressure into the compressor [Pa]
float64[] tamb  # ambient (compressor inlet) air temperature, measured [K]
float64[] pamb  # ambient (barometric) pressure, measured [Pa]
