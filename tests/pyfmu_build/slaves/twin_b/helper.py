"""Helper module whose name (helper) is shared by the two twin slaves, with different contents."""

OFFSET = 100.0
