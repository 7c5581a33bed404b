# vortexd-headless: one DNS name per ready replica (the router's per-session target).
# vortexd: one virtual address over every ready replica (the router's target for calls without a
# session: CreateSession, ListSessions, ServerInfo) and the metrics port for scraping.
apiVersion: v1
kind: Service
metadata:
  name: vortexd-headless
  labels:
    app.kubernetes.io/name: vortexd
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: vortexd
    app.kubernetes.io/component: replica
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
---
apiVersion: v1
kind: Service
metadata:
  name: vortexd
  labels:
    app.kubernetes.io/name: vortexd
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: vortexd
    app.kubernetes.io/component: replica
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
