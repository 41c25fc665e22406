"""IFC (BIM) to per-storey 2D occupancy grid maps, the first step of the OGM2PGBM method.

Kept free of heavy imports so that launchers can import the package before checking that
IfcOpenShell is installed. The pipeline lives in `pipeline.convert`, the command line in `cli.main`.
"""
