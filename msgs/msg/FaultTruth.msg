# Ground truth of the fault injected by the simulator, one per measurement sample,
# so that detection and isolation can be scored from a recorded bag.

uint8 NONE=0
uint8 COMPRESSOR_CONTAMINATION=1   # f1
uint8 THERMOCOUPLE_DRIFT=2         # f2
uint8 TURBINE_SEAL_DAMAGE=3        # f3
uint8 FUEL_ACTUATOR_FRICTION=4     # f4
uint8 UNKNOWN=255

std_msgs/Header header   # same stamp as the matching GasTurbineMeasurement
uint64 sample            # sample index of the matching measurement

uint8 fault              # injected fault (constants above); NONE before inception
string label             # fault name, e.g. "compressor_contamination"
float64 size             # full size of the injected fault, fraction of its nominal size [1]
float64 severity         # current severity along the ramp, 0 at inception .. 1 at full size [1]
uint64 inception         # inception sample of the fault (0 when fault == NONE)
uint64 ramp              # ramp length from inception to full size [samples]
