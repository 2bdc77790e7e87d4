"""The pure core: numpy, scipy and scikit-learn only, never bpy.

Everything here runs in plain Python so it can be tested, benchmarked and
reused by the headless tools without Blender.
"""
