# A cobot sweep as a Kubernetes Indexed Job: pod K runs shard K of 64 and
# writes /results/shard_K.csv; when the Job completes, one more pod (or any
# machine with the volume) runs the merge Job below:
#   cobot merge /results/sweep.csv /results/shard_0.csv ... /results/shard_63.csv
apiVersion: batch/v1
kind: Job
metadata:
  name: cobot-sweep
spec:
  completions: 64          # the shard count
  parallelism: 16          # pods at once
  completionMode: Indexed  # each pod gets JOB_COMPLETION_INDEX = K
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: cobot
          image: registry.example.org/cobot:0.1.0   # the binary and the world file
          resources:
            requests: { cpu: "2", memory: "256Mi" }
          command: ["/bin/sh", "-c"]
          args:
            - >-
              cobot sweep /worlds/my_cobot.toml
              --vary model.rho=normal:1:0.05 --vary sim.delay=0:10:11
              --samples 1000 --seed 7 --design lhs --threads 2 --quiet
              --shard "$JOB_COMPLETION_INDEX/64"
              --csv "/results/shard_$JOB_COMPLETION_INDEX.csv"
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: cobot-results }
---
# The merge, once the sweep's Job has completed
# (`kubectl wait --for=condition=complete job/cobot-sweep`): every shard named.
apiVersion: batch/v1
kind: Job
metadata:
  name: cobot-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/cobot:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              cobot merge /results/sweep.csv
              $(for k in $(seq 0 63); do echo /results/shard_$k.csv; done)
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: cobot-results }
