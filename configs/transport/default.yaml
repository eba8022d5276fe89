# Transport defaults (DESIGN.md section 12): safe on any network.
# A policy server listens on loopback only; nothing is found by multicast or gossip;
# a client connects to the endpoint it is given and listens nowhere.
# To expose the bus beyond this machine, start from secure.example.yaml.
mode: peer
listen: [tcp/127.0.0.1:17447]          # where `stack serve-policy` listens
streams_listen: [tcp/127.0.0.1:17448]  # where a running robot publishes its streams
multicast_scouting: false
gossip_scouting: false
shared_memory: true        # large payloads between processes of one host go through shm
reconnect_period_s: 0.2    # first retry after a lost link (then doubling, up to 2 s)
request_timeout_s: 2.0     # deadline of every remote policy request
