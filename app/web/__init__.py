"""The viser front end: server, classroom broadcast, client views, scene drawing, panels, hardening, recording."""
