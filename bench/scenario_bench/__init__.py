"""The scenario bench: as-built worlds from a BIM storey, simulated robot runs as rosbags, localizers played
against them, scored with evo. Entry point: bench/run (cli.py)."""
