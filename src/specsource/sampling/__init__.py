"""specsource.sampling."""
