"""Rover-side localisation with onnxruntime: numpy, onnxruntime, cv2 and the numpy core of
``planet_nn.search``; never torch."""
