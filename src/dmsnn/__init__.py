"""dmsnn: Differential Mapping Spiking Neural Network for sensor-based robot control."""

__version__ = "0.20.0"
