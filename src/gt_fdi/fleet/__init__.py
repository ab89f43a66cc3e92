"""Fleet monitoring: many turbines per site, simulated and monitored as arrays (no ROS).

* :mod:`gt_fdi.fleet.spec`: fleet files (TOML) -> sites -> turbines, each with a scenario;
* :mod:`gt_fdi.fleet.simulator`: every turbine of a site simulated ahead in blocks and stepped
  sample by sample as one array;
* :mod:`gt_fdi.fleet.batch`: the per-site arrays of residual steps and isolation decisions;
* :mod:`gt_fdi.fleet.generator`: the residual generator vectorised over turbines;
* :mod:`gt_fdi.fleet.monitor`: residuals, isolation and the operator state of every turbine;
* :mod:`gt_fdi.fleet.status`: operator state codes and names.

Each turbine's fields equal what the single-turbine classes give for the same measurements.
"""
