# The router: nginx (unprivileged image, port 8080) with deploy/nginx/vortexd.conf.template
# rendered into router-configmap.yaml. Stateless: any number of router pods route alike.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vortexd-router
  labels:
    app.kubernetes.io/name: vortexd-router
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: vortexd-router
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vortexd-router
    spec:
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 101
        runAsGroup: 101
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: nginx
          # The nginx version the router's tests run (Debian 12's nginx 1.22.1: Deploy.MultiReplica
          # routes through it, Deploy.K8sManifests loads this ConfigMap's config with it); the
          # image itself cannot be pulled and run here (no registry).
          image: nginxinc/nginx-unprivileged:1.22.1
          imagePullPolicy: IfNotPresent
          ports:
            - name: grpc
              containerPort: 8080
              protocol: TCP
          readinessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: grpc
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              cpu: "1"
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/nginx/conf.d
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: vortexd-router-config
