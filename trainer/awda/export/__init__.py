"""ONNX export of the task head with its manifest, and the export's self-check."""
