# The daemon's flags (/etc/vortexd/vortexd.conf); --replica-id comes from the pod name.
apiVersion: v1
kind: ConfigMap
metadata:
  name: vortexd-config
data:
  vortexd.conf: |
    listen = "0.0.0.0:50051"
    metrics-listen = "0.0.0.0:9464"
    # Plaintext without tokens on a non-loopback address must be asked for: the network in front
    # (router, NetworkPolicy) is the boundary here. For TLS and tokens see deploy/README.md
    # ("Durability and security"): tls-cert, tls-key, auth-tokens, then drop this line.
    allow-insecure-remote = true
    # Durable sessions on the replica's persistent volume (volumeClaimTemplates "data").
    data-dir = "/var/lib/vortexd"
    # Below terminationGracePeriodSeconds (45) of the StatefulSet.
    drain-timeout = 30
    max-sessions = 64
    solver-threads = 1
    log-level = "info"
