"""specsource.colourspace."""
