"""ONNX export of the query tower, map tower and factorised head."""
