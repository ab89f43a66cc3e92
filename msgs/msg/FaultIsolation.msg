# Isolated fault, one per Residuals message.

uint8 NONE=0
uint8 COMPRESSOR_CONTAMINATION=1   # f1
uint8 THERMOCOUPLE_DRIFT=2         # f2
uint8 TURBINE_SEAL_DAMAGE=3        # f3
uint8 FUEL_ACTUATOR_FRICTION=4     # f4
uint8 UNKNOWN=255

std_msgs/Header header   # stamp of the residuals the decision belongs to
uint64 sample            # sample index of those residuals

uint8 fault              # isolated fault (constants above); NONE while no fault is detected
string label             # fault name, e.g. "thermocouple_drift"
float64[] output         # raw classifier output (sigmoid units, one per code bit) [1]
float64 distance         # Euclidean distance from the output to the chosen class code [1]
bool detected            # a fault is detected for this sample
