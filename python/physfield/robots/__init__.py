"""Robots in the loop: ``ros`` (ROS 2 messages and rmw_zenoh's keys and tokens), ``link``
(a Zenoh session for a team's topics), ``fly`` (the evolved field flying a team) and
``team`` (a stand-in team of PhysField's own physics, for trying ``fly`` without
hardware)."""
