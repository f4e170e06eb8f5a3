"""LeRobot v3 datasets: the schema, readers and tools."""
