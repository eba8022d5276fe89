# Ablation row 9: no task-intent routing (selector and router see only the tokens).
base: core_tiny
routing_condition: none
