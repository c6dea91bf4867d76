# Defines a list of transforms (tf2_msgs, kilted; not on PyPI).
geometry_msgs/TransformStamped[] transforms
