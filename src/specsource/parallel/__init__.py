"""specsource.parallel."""
