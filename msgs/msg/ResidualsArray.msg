# Residuals of every turbine of a site for one measurement array (struct of arrays). Element i
# belongs to turbine ids[i]; per turbine the content of the Residuals message the single-turbine
# residual node publishes for the same measurements. A turbine is listed when that node would
# publish: not for a duplicate or late sample, nor for a turbine absent from the measurements.
# Per-turbine rows of 4 (residual, alarm) are flattened row-major: turbine i's qoc, toc,
# pocc, pccb at 4*i .. 4*i+3. Site-wide settings (bands, beta, mode, detector) appear once.

std_msgs/Header header   # stamp of the measurement array the residuals belong to; frame_id = site name
string[] ids             # turbine ids of the listed turbines
uint64[] sample          # each listed turbine's sample index

float64[] residual       # measured minus predicted outputs, 4 per turbine (see above) [unit of the output]
bool[] alarm             # residual outside its band, 4 per turbine (see above)
bool[] fault_detected    # detector decision per turbine (latched by default, as Residuals)
bool[] ready             # false while the turbine's delay lines fill, after a gap or on a rejected sample
float64[] ff_residual    # fuel-path residual per turbine; NaN when not ff_ready [kg/s]
bool[] ff_alarm          # ff_residual outside its band
bool[] ff_ready          # false while the turbine's fuel-path delay line fills
float64[] toc_parity_residual  # toc parity residual per turbine; NaN when not toc_parity_ready [K]
bool[] toc_parity_ready        # false while the turbine's parity delay line fills, or without a parity model
float64[] statistic      # detector statistic per turbine, NaN when not ready [1]
float64[] threshold      # its threshold per turbine [1]

float64[4] lower         # lower threshold of every turbine, mu - beta*sigma [unit of the output]
float64[4] upper         # upper threshold of every turbine, mu + beta*sigma [unit of the output]
float64 ff_lower         # lower threshold of ff_residual; NaN without a fuel-path model [kg/s]
float64 ff_upper         # upper threshold of ff_residual; NaN without a fuel-path model [kg/s]
float64 beta             # threshold width factor in use [1]
string mode              # prediction mode: "one_step" or "free_run"
string detector          # "cusum", "mewma", "chi2" (sequential) or "paper" (band rule)
float64 false_alarms_per_day  # budget the threshold is calibrated to; NaN for "paper" [1/day]
