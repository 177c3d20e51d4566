"""Simulated robots and sensors (MuJoCo); the control loop never imports this package."""
