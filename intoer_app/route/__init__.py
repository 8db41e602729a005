"""Route store: one SQLite file per recorded route."""
