# embertd replicas: a StatefulSet, so that each replica keeps its name (embertd-0,
# embertd-1, ...), by which the balancer hashes sessions onto it, and its own
# volume for the state_dir, from which a restarted replica restores its sessions.
apiVersion: v1
kind: Service
metadata:
  name: embertd
  labels: {app.kubernetes.io/name: embertd}
spec:
  # headless: one DNS name per replica (embertd-0.embertd.NAMESPACE.svc.cluster.local)
  clusterIP: None
  # a replica that restarts keeps its name in DNS, so its sessions keep waiting for it
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: embertd}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: embertd
  labels: {app.kubernetes.io/name: embertd}
spec:
  serviceName: embertd
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels: {app.kubernetes.io/name: embertd}
  template:
    metadata:
      labels: {app.kubernetes.io/name: embertd}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 998, fsGroup: 998}
      # the sessions are on disk before each answer: a stop ends at once
      terminationGracePeriodSeconds: 35
      containers:
        - name: embertd
          image: localhost/embert:latest
          command: [embertd]
          args:
            - --listen=0.0.0.0:50051
            - --model=/usr/share/embert/models/embert-small
            - --threads=2
            - --state-dir=/var/lib/embert/state
            - --durability=step
            - --metrics-listen=0.0.0.0:9464
            - --shutdown-grace-s=30
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          readinessProbe:
            exec: {command: [embert, health, --server, "127.0.0.1:50051", --sim, ""]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: [embert, health, --server, "127.0.0.1:50051", --sim, ""]}
            initialDelaySeconds: 30
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 8Gi}
          volumeMounts:
            - {name: state, mountPath: /var/lib/embert/state}
  volumeClaimTemplates:
    - metadata:
        name: state
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 1Gi}
