"""railvib_ros: elastic-wheel railway vehicle vibration, as a pure core and ROS 2 nodes.

The pure core (``railvib_ros.model``, ``railvib_ros.track``, ``railvib_ros.analysis``) imports
no ROS module; ``railvib_ros.nodes`` adapts it to topics, parameters and time. Importing the
package has no process-wide effect (the executables limit BLAS threads:
:mod:`railvib_ros.threads`).
"""
