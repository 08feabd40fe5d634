"""A browser's session without viser: the map editor and its undo history, the runner, the flight, files."""
