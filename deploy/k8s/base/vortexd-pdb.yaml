# Voluntary disruptions (drains, upgrades) take one replica at a time: its sessions are lost
# (memory only), the others keep theirs.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: vortexd
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: vortexd
      app.kubernetes.io/component: replica
