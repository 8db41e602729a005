"""The embedded default walk: a deterministic synthetic street, for machines with no data."""
