"""The core library: pure numpy/scipy, knows nothing of FMI."""
