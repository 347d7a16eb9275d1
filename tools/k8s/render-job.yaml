# tubemorph on Kubernetes: a rig Job, an Indexed Job of N render shards, and a
# merge Job, all on one shared volume (an example, not tested by CI).
#
# Kubernetes has no dependencies between Jobs, so apply them in order and
# wait for each one to complete:
#
#   kubectl apply -f render-job.yaml -l step=volume
#   # copy the scene and its meshes to /data on the volume, e.g. with a pod
#   # that mounts it and `kubectl cp`
#   kubectl apply -f render-job.yaml -l step=rig
#   kubectl wait --for=condition=complete --timeout=1h job/tubemorph-rig
#   kubectl apply -f render-job.yaml -l step=render
#   kubectl wait --for=condition=complete --timeout=24h job/tubemorph-render
#   kubectl apply -f render-job.yaml -l step=merge
#   kubectl wait --for=condition=complete --timeout=1h job/tubemorph-merge
#
# (`kubectl wait --for=condition=failed` in parallel tells a failure; a
# workflow engine such as Argo Workflows can chain the three instead.)
#
# Shards: with `completionMode: Indexed` every pod gets JOB_COMPLETION_INDEX
# (0 … completions−1); `tubemorph render --shard env --shards N` renders shard
# JOB_COMPLETION_INDEX+1 of N, so `completions` and `--shards` must be the
# same N. `parallelism` is how many run at once. A failed index is retried
# (backoffLimit) and writes its frames again; `tubemorph merge /data/out`
# exits 1 naming the missing frames if a shard never finished.
#
# Image: any image holding the tubemorph binary at /usr/local/bin/tubemorph
# (replace `registry.example/tubemorph:latest`).
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: tubemorph-data
  labels: {app: tubemorph, step: volume}
spec:
  # Shards on different nodes write the same folder at once: the volume must
  # be ReadWriteMany (NFS, CephFS, EFS, Filestore, ...). On a one-node
  # cluster ReadWriteOnce works too.
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tubemorph-rig
  labels: {app: tubemorph, step: rig}
spec:
  backoffLimit: 1
  template:
    metadata:
      labels: {app: tubemorph, step: rig}
    spec:
      restartPolicy: Never
      containers:
        - name: rig
          image: registry.example/tubemorph:latest
          workingDir: /data
          command: [sh, -c, "mkdir -p /data/out && exec tubemorph rig /data/scene.ron --out /data/out/rig.bin"]
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: tubemorph-data}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tubemorph-render
  labels: {app: tubemorph, step: render}
spec:
  completionMode: Indexed
  completions: 3        # N: the same as --shards below
  parallelism: 3        # shards running at once
  backoffLimit: 3       # retries over all indexes (Kubernetes ≥ 1.29 also has backoffLimitPerIndex)
  template:
    metadata:
      labels: {app: tubemorph, step: render}
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: registry.example/tubemorph:latest
          workingDir: /data
          # JOB_COMPLETION_INDEX is set by Kubernetes for an Indexed Job.
          command:
            - tubemorph
            - render
            - /data/scene.ron
            - --out
            - /data/out
            - --shard
            - env
            - --shards
            - "3"
            - --rig-cache
            - /data/out/rig.bin
            - --quiet
          resources:
            requests: {cpu: "1", memory: 2Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: tubemorph-data}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tubemorph-merge
  labels: {app: tubemorph, step: merge}
spec:
  backoffLimit: 0       # exit 1 = shards missing: rerun the render Job, not this
  template:
    metadata:
      labels: {app: tubemorph, step: merge}
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example/tubemorph:latest
          workingDir: /data
          command: [tubemorph, merge, /data/out]
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: tubemorph-data}
