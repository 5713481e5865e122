# The parts: an Indexed Job of N completions; pod I renders part I/N (Kubernetes sets
# JOB_COMPLETION_INDEX in each pod's environment). Keep `completions` and PARTS equal (run.sh
# sets both). Each part is written
# atomically to /work/parts; a pod that fails is retried (backoffLimitPerIndex) and, failing
# again, leaves its part missing, which the merge refuses.
apiVersion: batch/v1
kind: Job
metadata:
  name: lancer-render
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: lancer:latest
          env:
            - name: PARTS
              value: "8"
          command:
            - sh
            - -c
            - >-
              mkdir -p /work/parts &&
              exec lancer render /opt/lancer/scenes/seed-room.toml
              --part "${JOB_COMPLETION_INDEX}/${PARTS}"
              -o "/work/parts/part-${JOB_COMPLETION_INDEX}.exr"
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: lancer-work
