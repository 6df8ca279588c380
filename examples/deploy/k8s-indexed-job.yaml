# A Kubernetes Indexed Job: 16 pods, each generating one shard of the same dataset into a
# shared volume (JOB_COMPLETION_INDEX is the shard number), then a merge Job.
#
#   kubectl apply -f examples/deploy/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete job/isolate-dataset --timeout=4h
#   kubectl apply -f - <<< "$(sed -n '/^# --- merge/,$p' examples/deploy/k8s-indexed-job.yaml)"
#
# A pod that is evicted is restarted with the same index and resumes its shard.
# The image only needs the isolate binary and, without a GPU, mesa-vulkan-drivers.
apiVersion: batch/v1
kind: Job
metadata:
  name: isolate-dataset
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.org/isolate:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              isolate dataset --scenes 10000 --seed 1
              --shard "${JOB_COMPLETION_INDEX}/16"
              --out "/data/dataset/shard-${JOB_COMPLETION_INDEX}"
              --adapter auto
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: isolate-data}
---
# --- merge: run after the Job above has completed.
apiVersion: batch/v1
kind: Job
metadata:
  name: isolate-dataset-merge
spec:
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: registry.example.org/isolate:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              isolate dataset merge $(for k in $(seq 0 15); do echo /data/dataset/shard-$k; done)
              --out /data/dataset/merged
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: isolate-data}
