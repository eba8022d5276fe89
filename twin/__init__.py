"""The MuJoCo digital twin of the ALOHA: scenes, cameras, depth noise, tasks, experts, scoring."""
