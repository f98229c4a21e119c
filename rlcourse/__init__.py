"""rlcourse."""
