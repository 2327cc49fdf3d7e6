"""Output: HDF5 frames, ParaView series, gauges and the run summary, all written atomically."""
