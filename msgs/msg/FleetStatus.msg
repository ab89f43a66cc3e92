# Operator summary of a site: the state of every turbine (one message per site, on every change
# of a state and at least every status period). States: ok, detecting (a fault is detected and
# the isolator gathers evidence), a named fault (its fault code 1-4), unknown (detected, no
# known fault fits) and no_data (nothing usable: absent, or residuals not ready).

uint8 STATE_OK=0
uint8 COMPRESSOR_CONTAMINATION=1   # f1 named
uint8 THERMOCOUPLE_DRIFT=2         # f2 named
uint8 TURBINE_SEAL_DAMAGE=3        # f3 named
uint8 FUEL_ACTUATOR_FRICTION=4     # f4 named
uint8 STATE_DETECTING=5
uint8 STATE_UNKNOWN=6
uint8 STATE_NO_DATA=7

std_msgs/Header header   # stamp of the latest measurement array included; frame_id = site name
string site              # site name
string[] ids             # every turbine of the site, in the site's order
uint8[] state            # operator state per turbine (constants above)
string[] state_label     # name of each state: "ok", "detecting", a fault name, "unknown", "no_data"
uint64[] since           # sample index of the turbine's first sample in its current state
uint64[] last_sample     # latest sample index received per turbine (0 before the first)
float64[] confidence     # confidence of the named fault, NaN unless a fault is named [1]
float64[] size           # estimated size of the named fault, NaN unless a fault is named [size_unit]
string[] size_unit       # unit of size per turbine ("" unless a fault is named)

uint32 n_ok              # turbines in state ok
uint32 n_detecting       # turbines in state detecting
uint32 n_fault           # turbines with a named fault (states 1-4)
uint32 n_unknown         # turbines in state unknown
uint32 n_no_data         # turbines in state no_data
