# After the embert-eval Job: one pod that merges its shards into /results/merged.json
# and prints the table (kubectl logs pod/embert-eval-merge).
apiVersion: v1
kind: Pod
metadata:
  name: embert-eval-merge
  labels: {app.kubernetes.io/name: embert-eval-merge}
spec:
  restartPolicy: Never
  securityContext: {runAsNonRoot: true, runAsUser: 998, fsGroup: 998}
  containers:
    - name: merge
      image: localhost/embert:latest
      command: [sh, -c, 'embert eval-merge /results/shard-*.json --json /results/merged.json']
      volumeMounts:
        - {name: results, mountPath: /results}
  volumes:
    - name: results
      persistentVolumeClaim: {claimName: embert-eval-results}
