"""KF-RBFNN gain tuner: RBF network, Kalman-trained weights, Lévy-flight GA, artifact, tuner node."""

#: Package version; equals package.xml and setup.py (tested).
__version__ = '0.1.0'
