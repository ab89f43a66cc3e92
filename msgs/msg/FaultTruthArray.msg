# Ground truth of the faults injected by the fleet simulator, one message per site per sample,
# beside the matching GasTurbineMeasurementArray (same ids, same order). Codes as in FaultTruth.

uint8 NONE=0
uint8 COMPRESSOR_CONTAMINATION=1   # f1
uint8 THERMOCOUPLE_DRIFT=2         # f2
uint8 TURBINE_SEAL_DAMAGE=3        # f3
uint8 FUEL_ACTUATOR_FRICTION=4     # f4
uint8 UNKNOWN=255

std_msgs/Header header   # same stamp and frame_id as the matching GasTurbineMeasurementArray
string[] ids             # turbine ids, as in the matching measurement array
uint64[] sample          # each turbine's sample index, as in the matching measurement array

uint8[] fault            # injected fault per turbine (constants above); NONE before inception
float64[] size           # full size of each turbine's injected fault, as FaultTruth.size (0 for NONE) [1]
