"""Maps: the grid of columns and levels, its movement rules and move tables, map files, generators and importers."""
