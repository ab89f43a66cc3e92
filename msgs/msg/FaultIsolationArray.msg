# Isolated faults of every turbine of a site for one residuals array (struct of arrays). Element
# i belongs to turbine ids[i]; per turbine the content of the FaultIsolation message the
# single-turbine classifier node publishes for the same residuals, listed whenever that node
# would publish. Fault codes as in FaultIsolation.

uint8 NONE=0
uint8 COMPRESSOR_CONTAMINATION=1   # f1
uint8 THERMOCOUPLE_DRIFT=2         # f2
uint8 TURBINE_SEAL_DAMAGE=3        # f3
uint8 FUEL_ACTUATOR_FRICTION=4     # f4
uint8 UNKNOWN=255

std_msgs/Header header   # stamp of the residuals array the decisions belong to; frame_id = site name
string[] ids             # turbine ids of the listed turbines
uint64[] sample          # each listed turbine's sample index

uint8[] fault            # isolated fault per turbine (constants above); NONE while no fault is detected
string[] label           # fault name per turbine, e.g. "thermocouple_drift"
uint32 output_width      # number of output values per turbine (2 paper, 4 default)
float64[] output         # output_width values per turbine, flattened row-major, as FaultIsolation.output [1]
float64[] distance       # per turbine, as FaultIsolation.distance [1]
bool[] detected          # a fault is detected for the turbine's sample
float64[] confidence     # per turbine, as FaultIsolation.confidence [1]
float64[] size           # estimated fault size once a class is named, else NaN [size_unit]
float64[] size_uncertainty  # one standard deviation of size (NaN when size is NaN) [size_unit]
string[] size_unit       # unit of size per turbine, e.g. "K" or "% flow capacity"
string isolator          # "default", "direction" or "paper", for every turbine of the site
