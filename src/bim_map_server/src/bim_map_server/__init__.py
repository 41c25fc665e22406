"""Python tools of the bim_map_server package (the offline IFC to occupancy-grid converter)."""
