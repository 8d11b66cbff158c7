"""rotor_dynamics_ros: tool-point FRFs of a spinning spindle-holder-tool assembly and chatter-free
depths of cut, after Özşahin, Özgüven & Budak (2014), with a ROS 2 node around it."""

__version__ = "0.1.0"
