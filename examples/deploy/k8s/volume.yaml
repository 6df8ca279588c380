# The shared volume every shard pod writes its own folder in and the merge reads: a
# ReadWriteMany claim (NFS, CephFS, EFS, Filestore, Azure Files...; name your cluster's
# class in storageClassName). Requires Kubernetes 1.29 or later (see dataset-cpu.yaml).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: isolate-data
  labels: {app.kubernetes.io/name: isolate}
spec:
  accessModes: [ReadWriteMany]
  # storageClassName: nfs-client
  resources:
    requests:
      storage: 100Gi
