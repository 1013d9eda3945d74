"""Command-line entry points for the offline jobs (no ROS import)."""
from railvib_ros.threads import limit_blas_threads

limit_blas_threads()  # a package of executables: one BLAS thread
