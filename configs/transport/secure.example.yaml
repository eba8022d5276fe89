# Exposing the bus beyond this machine (docs/transport.md explains every line).
#
# Copy this file, put your own certificate paths in it, and pass it to both sides:
#   GPU host:   stack serve-policy --policy CKPT --listen tls/0.0.0.0:17447 --transport my.yaml
#   robot host: stack run ... --policy zenoh:tls/gpu-host.lan:17447 --transport my.yaml
# Every link is TLS; the listener checks the other side's certificate (mTLS), so only
# holders of a certificate signed by your CA can connect at all. The access-control
# list then says who may do what: only the executor publishes commands and queries
# the policy; watchers (any other authenticated client) may only read robot streams.
mode: peer
listen: [tls/0.0.0.0:17447]          # the policy server (GPU host)
streams_listen: [tls/0.0.0.0:17448]  # the robot's streams (robot host)
multicast_scouting: false
gossip_scouting: false      # keep the topology what you configured: ACLs depend on it
shared_memory: true
reconnect_period_s: 0.2
request_timeout_s: 2.0
tls:
  root_ca_certificate: /etc/core-vla/tls/ca.pem           # your CA
  listen_certificate: /etc/core-vla/tls/this-host.pem     # this host's certificate
  listen_private_key: /etc/core-vla/tls/this-host.key
  enable_mtls: true                                       # connecting sides need one too
  connect_certificate: /etc/core-vla/tls/executor.pem     # who this side is (CN = executor)
  connect_private_key: /etc/core-vla/tls/executor.key
  verify_name_on_connect: true
# Or (or also) user/password on top of TLS: the listener reads `user:password` lines
# from dictionary_file; a connecting side names itself with user + password_file.
auth:
  user: ""
  password_file: ""
  dictionary_file: ""
access_control:
  enabled: true
  default_permission: deny
  rules:
    - id: serve-policy          # the policy server tells the executor what it serves
      messages: [declare_queryable, reply, liveliness_token]
      flows: [egress]
      permission: allow
      key_exprs: [policy/*/infer, policy/*/meta, policy/*/alive]
    - id: query-policy          # ... and takes its queries
      messages: [query]
      flows: [ingress]
      permission: allow
      key_exprs: [policy/*/infer, policy/*/meta]
    - id: take-commands         # a robot node accepts commands ...
      messages: [put]
      flows: [ingress]
      permission: allow
      key_exprs: [aloha/*/cmd]
    - id: want-commands         # ... and says it wants them
      messages: [declare_subscriber]
      flows: [egress]
      permission: allow
      key_exprs: [aloha/*/cmd]
    - id: watch-subscribe       # anyone authenticated may subscribe to the streams ...
      messages: [declare_subscriber]
      flows: [ingress]
      permission: allow
      key_exprs: &streams [aloha/*/state, aloha/*/health, aloha/*/cmd, aloha/*/cams/*/rgb,
                           aloha/*/cams/*/depth]
    - id: watch-receive         # ... and receive them, but publishes nothing
      messages: [put]
      flows: [egress]
      permission: allow
      key_exprs: *streams
  subjects:
    - id: executor-by-certificate
      cert_common_names: [executor]
    - id: executor-by-password
      usernames: [executor]
    - id: watchers-by-certificate
      cert_common_names: [viewer]
    - id: watchers-by-password
      usernames: [viewer]
  policies:
    - id: executor
      rules: [serve-policy, query-policy, take-commands, want-commands, watch-subscribe,
              watch-receive]
      subjects: [executor-by-certificate, executor-by-password]
    - id: watchers
      rules: [watch-subscribe, watch-receive]
      subjects: [watchers-by-certificate, watchers-by-password]
