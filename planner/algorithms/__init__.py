"""Planners: the snapshot stream, the parameter table, the registry, the colony kernel, BACA, IACA, GA, A*, explain."""
