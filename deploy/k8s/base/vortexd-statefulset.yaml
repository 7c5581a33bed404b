# The replicas: vortexd-0, vortexd-1, ... each reachable as
# vortexd-N.vortexd-headless.vortexd.svc.cluster.local. Session ids are "vortexd-N.<id>".
# Sessions are durable per replica (data-dir on the replica's own PersistentVolumeClaim
# "data-vortexd-N"): a replica that restarts comes back under the same name and id and recovers
# its sessions before it reports ready; while it is away the router answers UNAVAILABLE for
# them. Sessions do not move to another replica (each store belongs to one replica).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: vortexd
  labels:
    app.kubernetes.io/name: vortexd
    app.kubernetes.io/component: replica
spec:
  serviceName: vortexd-headless
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: vortexd
      app.kubernetes.io/component: replica
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vortexd
        app.kubernetes.io/component: replica
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: vortexd
          image: vortexd
          imagePullPolicy: IfNotPresent
          args: ["--replica-id", "$(POD_NAME)"]
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/vortexd
              readOnly: true
            - name: data
              mountPath: /var/lib/vortexd
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: vortexd-config
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
        labels:
          app.kubernetes.io/name: vortexd
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
