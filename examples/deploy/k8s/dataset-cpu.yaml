# The shards of one dataset as a Kubernetes Indexed Job, on CPU nodes (Mesa lavapipe in
# the image renders without a GPU): 16 pods, shard k = JOB_COMPLETION_INDEX, each writing
# /data/dataset/shard-k on the shared volume (volume.yaml). A pod that fails or is evicted
# is retried with the same index (backoffLimitPerIndex) and resumes its shard: finished
# samples are verified and kept.
#
# Requires Kubernetes 1.29 or later (backoffLimitPerIndex: beta, on by default, in 1.29;
# GA in 1.33). The image: the Containerfile at the repository's root, built as
# localhost/isolate:0.1.0; push it to your registry and name it here and in merge.yaml.
#
#   kubectl apply -f examples/deploy/k8s/volume.yaml
#   kubectl apply -f examples/deploy/k8s/dataset-cpu.yaml -f examples/deploy/k8s/merge.yaml
#   kubectl wait --for=condition=complete job/isolate-dataset-merge --timeout=24h
#
# The merge (merge.yaml) cannot start early: its pod waits, in an init container, until every
# shard folder holds its manifest.json (written last, when the shard is complete), for at
# most its activeDeadlineSeconds.
apiVersion: batch/v1
kind: Job
metadata:
  name: isolate-dataset
  labels: {app.kubernetes.io/name: isolate, app.kubernetes.io/component: shards}
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    metadata:
      labels: {app.kubernetes.io/name: isolate, app.kubernetes.io/component: shards}
    spec:
      restartPolicy: Never
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}

      containers:
        - name: shard
          image: localhost/isolate:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec isolate dataset --scenes 10000 --seed 1
              --shard "${JOB_COMPLETION_INDEX}/16"
              --out "/data/dataset/shard-${JOB_COMPLETION_INDEX}"
              --adapter software

          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: isolate-data}
