# A campaign as a Kubernetes Indexed Job: one pod per shard, then one merge.
#
#   kubectl apply -f deploy/campaigns/k8s-indexed-job.yaml -l step=shards
#   kubectl wait --for=condition=complete job/pacc-campaign --timeout=4h
#   kubectl apply -f deploy/campaigns/k8s-indexed-job.yaml -l step=merge
#
# Each pod gets JOB_COMPLETION_INDEX (0 .. completions-1) and runs shard INDEX+1 of
# `completions` into its own folder on a shared volume. Every run draws from (campaign seed, run
# index) alone, so a pod draws what the whole campaign would, whichever node it lands on. Each
# shard is independent: every run starts its own sim-server, agents and leader on the pod's
# loopback network, so no Zenoh traffic leaves the pod and no router or Service is needed.
# The image is assumed to hold the workspace's release binaries and deploy/ (with MuJoCo's
# library, deploy/install-mujoco.sh) at /pacc.
apiVersion: batch/v1
kind: Job
metadata:
  name: pacc-campaign
  labels: { step: shards }
spec:
  completionMode: Indexed
  completions: 10          # the number of shards (N in --shard I/N)
  parallelism: 10
  backoffLimit: 20         # a pod that failed is retried; a shard re-run draws the same
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.org/pacc-rs:latest
          workingDir: /pacc
          resources:
            requests: { cpu: "2", memory: 2Gi }   # one run at a time (--jobs 1)
          env:
            - name: SHARDS
              value: "10"  # keep equal to completions
          command: ["/bin/sh", "-c"]
          args:
            - >-
              target/release/pacc campaign deploy/campaigns/rr-rigid.toml
              --shard $((JOB_COMPLETION_INDEX+1))/$SHARDS
              --out /results/shard-$JOB_COMPLETION_INDEX --jobs 1
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: pacc-results }   # ReadWriteMany
---
# The merge, once every shard is done: reads each shard's campaign.json, refuses shards of
# another campaign and runs found twice, lists the missing runs (exit 1), and writes
# /results/merged/{campaign.json,campaign.md,falls.png} referring to the shards' run folders.
apiVersion: batch/v1
kind: Job
metadata:
  name: pacc-campaign-merge
  labels: { step: merge }
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/pacc-rs:latest
          workingDir: /pacc
          command: ["/bin/sh", "-c"]
          args:
            - target/release/pacc campaign-merge --out /results/merged /results/shard-*
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: pacc-results }
