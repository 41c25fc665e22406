"""Run the converter as `python -m bim_map_server.ifc2ogm`."""
import sys

from bim_map_server.ifc2ogm.cli import main

sys.exit(main())
