"""Plant components composed by the simulator: friction, motor and sensors."""
