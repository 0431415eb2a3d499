# embert-sim replicas: a Deployment. Its pods have no stable names, so the balancer
# finds them through the headless Service's DNS records (server-template); an
# episode lives in the memory of its pod and ends with it.
apiVersion: v1
kind: Service
metadata:
  name: embert-sim
  labels: {app.kubernetes.io/name: embert-sim}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: embert-sim}
  ports:
    - {name: grpc, port: 50061, targetPort: grpc}
    - {name: metrics, port: 9465, targetPort: metrics}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: embert-sim
  labels: {app.kubernetes.io/name: embert-sim}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: embert-sim}
  template:
    metadata:
      labels: {app.kubernetes.io/name: embert-sim}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 998}
      containers:
        - name: embert-sim
          image: localhost/embert:latest
          command: [embert-sim]
          args:
            - serve
            - --listen=0.0.0.0:50061
            - --render-threads=2
            - --platform=surfaceless
            - --alfred=/data/alfred
            - --metrics-listen=0.0.0.0:9465
          ports:
            - {name: grpc, containerPort: 50061}
            - {name: metrics, containerPort: 9465}
          readinessProbe:
            exec: {command: [embert, health, --server, "", --sim, "127.0.0.1:50061"]}
            periodSeconds: 5
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 6Gi}
          volumeMounts:
            - {name: alfred, mountPath: /data/alfred, readOnly: true}
      volumes:
        # the ALFRED data (docs/operations.md): a read-only claim prepared beforehand
        - name: alfred
          persistentVolumeClaim: {claimName: alfred-data, readOnly: true}
