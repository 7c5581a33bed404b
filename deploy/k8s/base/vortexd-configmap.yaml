# The daemon's flags (/etc/vortexd/vortexd.conf); --replica-id comes from the pod name.
apiVersion: v1
kind: ConfigMap
metadata:
  name: vortexd-config
data:
  vortexd.conf: |
    listen = "0.0.0.0:50051"
    metrics-listen = "0.0.0.0:9464"
    # Below terminationGracePeriodSeconds (45) of the StatefulSet.
    drain-timeout = 30
    max-sessions = 64
    solver-threads = 1
    log-level = "info"
