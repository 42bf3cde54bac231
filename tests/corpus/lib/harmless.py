"""A user library that defines nothing."""
