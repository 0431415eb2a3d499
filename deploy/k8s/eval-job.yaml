# `embert eval` of valid_seen in 4 shards: an Indexed Job whose pod I runs
# `embert eval --shard I/4` through the balancer and writes /results/shard-I.json on
# a shared claim; eval-merge.yaml then merges them (docs/operations.md, "Replicas").
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: embert-eval-results
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 1Gi}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: embert-eval
  labels: {app.kubernetes.io/name: embert-eval}
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 4
  template:
    metadata:
      labels: {app.kubernetes.io/name: embert-eval}
    spec:
      restartPolicy: Never
      securityContext: {runAsNonRoot: true, runAsUser: 998, fsGroup: 998}
      containers:
        - name: eval
          image: localhost/embert:latest
          command: [embert]
          args:
            - eval
            - --split=valid_seen
            - --server=embert-balancer:50050
            - --sim=embert-balancer:50060
            - --jobs=4
            - --shard=$(JOB_COMPLETION_INDEX)/4
            - --json=/results/shard-$(JOB_COMPLETION_INDEX).json
          env:
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef: {fieldPath: "metadata.annotations['batch.kubernetes.io/job-completion-index']"}
          resources:
            requests: {cpu: 500m, memory: 256Mi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: embert-eval-results}
