# What clients connect to: vortexd-router.vortexd.svc.cluster.local:50051 (expose it with a
# LoadBalancer or an Ingress that speaks HTTP/2 as needed).
apiVersion: v1
kind: Service
metadata:
  name: vortexd-router
  labels:
    app.kubernetes.io/name: vortexd-router
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: vortexd-router
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
