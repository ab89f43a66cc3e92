"""gt-fdi fleet nodes: fleet_sim_node and fleet_fdi_node (thin adapters over gt_fdi.fleet)."""
