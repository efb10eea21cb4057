"""Results a person can look at."""
