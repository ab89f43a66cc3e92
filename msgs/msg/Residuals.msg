# Residuals r = y - y_hat of the predictor bank, with the threshold bands
# mu +/- beta*sigma learned on fault-free data. Array order: qoc, toc, pocc, pccb.
# Each element is in the unit of its output: [N*m], [K], [Pa], [Pa].

std_msgs/Header header   # stamp of the measurement the residuals belong to
uint64 sample            # sample index of that measurement

float64[4] residual      # measured minus predicted output [unit of the output]
float64[4] lower         # lower threshold, mu - beta*sigma [unit of the output]
float64[4] upper         # upper threshold, mu + beta*sigma [unit of the output]
bool[4] alarm            # residual outside its band
bool fault_detected      # detector decision for this sample (see detector; latched by default)
bool ready               # false while the delay lines fill, after a gap, or on a rejected sample
float64 beta             # threshold width factor in use [1]
string mode              # prediction mode: "one_step" or "free_run"

float64 ff_residual      # fuel-path residual: ff minus its prediction from past ff and av [kg/s]; NaN when not ff_ready
float64 ff_lower         # lower threshold of ff_residual, mu - beta*sigma [kg/s]; NaN without a fuel-path model
float64 ff_upper         # upper threshold of ff_residual, mu + beta*sigma [kg/s]; NaN without a fuel-path model
bool ff_alarm            # ff_residual outside its band; not part of alarm
bool ff_ready            # false while the fuel-path delay line fills, after a gap or a rejected sample

float64 toc_parity_residual  # toc parity residual: toc minus its linear prediction from av, ff, qoc, pocc, pccb [K]; NaN when not toc_parity_ready
bool toc_parity_ready        # false while the parity delay line fills, after a gap or a rejected sample, or without a parity model

# Decision of the detector named in `detector`: the calibrated sequential detector (default;
# latched, clears after a hold below a fraction of the threshold) or "paper" (the band rule).
float64 statistic        # detector statistic of this sample, NaN when not ready [1]
float64 threshold        # its threshold: the decision rises when statistic > threshold [1]
string detector          # "cusum", "mewma", "chi2" (sequential) or "paper" (band rule)
float64 false_alarms_per_day  # budget the threshold is calibrated to [1/day]; NaN for "paper"
