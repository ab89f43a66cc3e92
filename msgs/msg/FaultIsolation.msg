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
float64[] output         # paper: raw sigmoid outputs, one per code bit; default: class
                         # probabilities for f1..f4 [1]
float64 distance         # paper: distance from output to the class code; default:
                         # Mahalanobis distance of the symptom direction to the nearest class [1]
bool detected            # a fault is detected for this sample
string isolator          # "default", "direction" (docs/isolation.md) or "paper" (NaN / "" below)
float64 confidence       # score of the published class: window mean of its calibrated
                         # per-sample probability (a rejected sample counts 0), not the
                         # probability that the name is right (docs/isolation.md); for UNKNOWN
                         # the leading class's score (below the commit level); 0 for NONE [1]
float64 size             # estimated fault size once a class is named, else NaN [size_unit]
float64 size_uncertainty # one standard deviation of size (NaN when size is NaN) [size_unit]
string size_unit         # unit of size, e.g. "K" or "% flow capacity"
