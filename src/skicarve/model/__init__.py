"""The model layer: the ski, snow laws, loads, geometry, the skiing equation, constants and
cross-section properties. Imports nothing of skicarve but the kernels and the errors."""
