apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: vortexd-router
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: vortexd-router
