"""Rover-side localisation with onnxruntime: imports numpy, onnxruntime, cv2, yaml only."""
