# One shard of a quadmpc sweep per completion index of a Kubernetes
# Indexed Job. quadmpc reads the shard from JOB_COMPLETION_INDEX and the
# shard count from QUADMPC_SHARDS, which must equal .spec.completions
# (docs/sweeps.md, 'On a cluster'). The results volume collects the shards;
# merge them with `quadmpc sweep merge /results/gust/shard-* --out /results/gust/merged`.
apiVersion: batch/v1
kind: Job
metadata:
  name: quadmpc-sweep-gust
spec:
  completions: 10
  parallelism: 10
  completionMode: Indexed
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: quadmpc:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              quadmpc sweep /quadmpc/scenarios/gust.toml --samples 10000 --seed 1
              --jobs 4 --telemetry none --out /results/gust/shard-$JOB_COMPLETION_INDEX
          env:
            - name: QUADMPC_SHARDS
              value: "10"
          resources:
            requests:
              cpu: "4"
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: quadmpc-results
