# Ablation row 10: the routing condition pooled over all VL tokens, g = AvgPool(C_vl).
base: core_tiny
routing_condition: vl
