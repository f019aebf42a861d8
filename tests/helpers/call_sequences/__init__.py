"""Drive FMI 2.0 co-simulation FMUs call by call through their binaries (ctypes), and check random call sequences
against the standard's state machine."""
