"""specsource.preview."""
