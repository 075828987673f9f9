"""Bring-up of the whole stack from one YAML file.

Modules:
    config: the YAML schema, checked whole (no rclpy).
    processes: command lines, the supervisor that starts, watches and stops the processes
        in order (no rclpy).
    readiness: waiting through DDS until each node is up (rclpy).
    signals: SIGINT / SIGTERM handlers that ask for an ordered stop.
"""
