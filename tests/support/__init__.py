"""Test support shared by the suite (node processes, DDS isolation, scenario files)."""
