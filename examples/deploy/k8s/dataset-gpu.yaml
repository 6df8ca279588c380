# The shards of one dataset as a Kubernetes Indexed Job on GPU nodes: as dataset-cpu.yaml
# (read it first), each pod with one NVIDIA GPU. Vulkan needs the driver's graphics
# libraries in the container: NVIDIA_DRIVER_CAPABILITIES must include graphics (the NVIDIA
# container toolkit then mounts the Vulkan ICD), and the nodes need the NVIDIA device plugin
# (nvidia.com/gpu). Requires Kubernetes 1.29 or later.
#
#   kubectl apply -f examples/deploy/k8s/volume.yaml
#   kubectl apply -f examples/deploy/k8s/dataset-gpu.yaml -f examples/deploy/k8s/merge.yaml
#   kubectl wait --for=condition=complete job/isolate-dataset-merge --timeout=24h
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
      tolerations:
        - {key: nvidia.com/gpu, operator: Exists, effect: NoSchedule}
      containers:
        - name: shard
          image: localhost/isolate:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec isolate dataset --scenes 10000 --seed 1
              --shard "${JOB_COMPLETION_INDEX}/16"
              --out "/data/dataset/shard-${JOB_COMPLETION_INDEX}"
              --adapter gpu
          env:
            - {name: NVIDIA_VISIBLE_DEVICES, value: all}
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "compute,utility,graphics"}
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi, nvidia.com/gpu: 1}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: isolate-data}
