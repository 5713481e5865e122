# The shared volume every render pod writes its part to and the merge pod reads from.
# ReadWriteMany: the pods of the Indexed Job may run on different nodes (NFS, CephFS, EFS,
# Azure Files... whatever storage class the cluster offers for it).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lancer-work
spec:
  accessModes:
    - ReadWriteMany
  resources:
    requests:
      storage: 10Gi
