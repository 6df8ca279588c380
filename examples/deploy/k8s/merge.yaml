# The merge of the shards of dataset-cpu.yaml or dataset-gpu.yaml into /data/dataset/merged.
# Safe to apply together with them: an init container waits until every shard folder holds
# its manifest.json (each shard writes it last, once complete), checking once a minute, and
# the Job gives up after activeDeadlineSeconds (24 h). The merge is idempotent: a restarted
# pod finds its own finished output, verifies it and succeeds; re-applying an unchanged Job
# changes nothing. SHARDS must equal the shard Job's completions. Requires Kubernetes 1.29+.
# ($$ is Kubernetes' escape for a $ the shell is to see: it expands $(NAME) itself.)
apiVersion: batch/v1
kind: Job
metadata:
  name: isolate-dataset-merge
  labels: {app.kubernetes.io/name: isolate, app.kubernetes.io/component: merge}
spec:
  backoffLimit: 3
  activeDeadlineSeconds: 86400
  template:
    metadata:
      labels: {app.kubernetes.io/name: isolate, app.kubernetes.io/component: merge}
    spec:
      restartPolicy: OnFailure
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      initContainers:
        - name: wait-for-shards
          image: localhost/isolate:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              k=0; while [ "$k" -lt "$SHARDS" ]; do
              if [ -f "/data/dataset/shard-$k/manifest.json" ]; then k=$$((k + 1));
              else echo "waiting for shard $k"; sleep 60; fi; done
          env:
            - {name: SHARDS, value: "16"}
          volumeMounts:
            - {name: data, mountPath: /data}
      containers:
        - name: merge
          image: localhost/isolate:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec isolate dataset merge
              $$(k=0; while [ "$k" -lt "$SHARDS" ]; do echo "/data/dataset/shard-$k"; k=$$((k + 1)); done)
              --out /data/dataset/merged
          env:
            - {name: SHARDS, value: "16"}
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: isolate-data}
