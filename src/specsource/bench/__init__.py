"""specsource.bench."""
