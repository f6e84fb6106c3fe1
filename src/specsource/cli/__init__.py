"""specsource.cli."""
