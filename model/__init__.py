"""The docking-distance network (PyTorch): features, split, training, evaluation, baselines,
figures, noise floor, and the TorchScript predictor used on the robot. See README.md."""
