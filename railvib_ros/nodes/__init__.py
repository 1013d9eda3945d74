"""ROS 2 nodes of railvib_ros: thin adapters from the pure core to topics, parameters and time.

Node names, executables and topics are described once in :mod:`railvib_ros.protocol.graph`; the
shared start-up, spin and shutdown plumbing lives in :mod:`railvib_ros.nodes.common`.
"""
from railvib_ros.threads import limit_blas_threads

limit_blas_threads()  # a package of executables: one BLAS thread
