"""The ``uav-aco`` command line: every argparse parser and command (a leaf: nothing in the core imports it)."""
