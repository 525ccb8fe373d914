"""kiwi_controller's Python modules (the ROS messages are kiwi_controller.msg / .action).

Nothing is imported here: `import kiwi_controller.msg` must work without python-can.
"""
