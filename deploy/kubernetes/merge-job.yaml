# The merge: run once the render Job is complete (Kubernetes has no job dependencies; run.sh
# waits with `kubectl wait --for=condition=complete`). It refuses a missing, duplicate or
# foreign part and then writes nothing.
apiVersion: batch/v1
kind: Job
metadata:
  name: lancer-merge
spec:
  completions: 1
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: lancer:latest
          command:
            - sh
            - -c
            - >-
              mkdir -p /work/out &&
              exec lancer merge /work/parts/part-*.exr -o /work/out/seed-room.png
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: lancer-work
