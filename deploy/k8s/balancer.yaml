# The balancer: HAProxy 2.6 with the configuration of deploy/haproxy.cfg adapted to
# the cluster's names. Clients reach embertd at embert-balancer:50050 and embert-sim at
# embert-balancer:50060; any number of balancer replicas agree, since the hash of a
# session's id alone picks its replica.
apiVersion: v1
kind: ConfigMap
metadata:
  name: embert-balancer
  labels: {app.kubernetes.io/name: embert-balancer}
data:
  haproxy.cfg: |
    # deploy/haproxy.cfg for Kubernetes: the embertd replicas by their StatefulSet names,
    # the embert-sim pods from their headless Service's DNS records (server-template).
    # POD_NAMESPACE comes from the Deployment (the downward API).
    global
        log stderr format raw local0 notice
        maxconn 4096

    # the cluster's DNS; a name that stops resolving (a pod being replaced) keeps its
    # last address for an hour, so its keys stay on it and its sessions wait for it
    resolvers kube
        parse-resolv-conf
        hold valid 5s
        hold nx 1h
        hold timeout 1h
        hold refused 1h

    defaults
        mode http
        log global
        timeout connect 1s
        timeout client 10m
        timeout server 120s
        timeout check 2s
        retries 3
        retry-on conn-failure empty-response response-timeout
        default-server proto h2 resolvers kube init-addr last,libc,none

    frontend embertd
        bind :50050 proto h2
        use_backend embertd_any unless { req.hdr(x-embert-session) -m found }
        default_backend embertd_sessions

    backend embertd_sessions
        balance hdr(x-embert-session)
        hash-type consistent
        server embertd-0 "embertd-0.embertd.${POD_NAMESPACE}.svc.cluster.local:50051" id 1
        server embertd-1 "embertd-1.embertd.${POD_NAMESPACE}.svc.cluster.local:50051" id 2
        server embertd-2 "embertd-2.embertd.${POD_NAMESPACE}.svc.cluster.local:50051" id 3

    backend embertd_any
        balance roundrobin
        option redispatch
        option tcp-check
        tcp-check connect
        tcp-check send-binary 505249202a20485454502f322e300d0a0d0a534d0d0a0d0a00000004000000000000004b0104000000018386041c2f677270632e6865616c74682e76312e4865616c74682f436865636b01096c6f63616c686f73740f10106170706c69636174696f6e2f677270630002746508747261696c6572730000050001000000010000000000
        tcp-check expect binary 00000000020801
        default-server check inter 2s fall 2 rise 1
        server embertd-0 "embertd-0.embertd.${POD_NAMESPACE}.svc.cluster.local:50051" id 1
        server embertd-1 "embertd-1.embertd.${POD_NAMESPACE}.svc.cluster.local:50051" id 2
        server embertd-2 "embertd-2.embertd.${POD_NAMESPACE}.svc.cluster.local:50051" id 3

    frontend embert_sim
        bind :50060 proto h2
        use_backend embert_sim_any unless { req.hdr(x-embert-session) -m found }
        default_backend embert_sim_episodes

    # up to 8 pods, as many as the Service's records name
    backend embert_sim_episodes
        balance hdr(x-embert-session)
        hash-type consistent
        server-template embert-sim- 8 "embert-sim.${POD_NAMESPACE}.svc.cluster.local:50061" init-addr none

    backend embert_sim_any
        balance roundrobin
        option redispatch
        option tcp-check
        tcp-check connect
        tcp-check send-binary 505249202a20485454502f322e300d0a0d0a534d0d0a0d0a00000004000000000000004b0104000000018386041c2f677270632e6865616c74682e76312e4865616c74682f436865636b01096c6f63616c686f73740f10106170706c69636174696f6e2f677270630002746508747261696c6572730000050001000000010000000000
        tcp-check expect binary 00000000020801
        server-template embert-sim- 8 "embert-sim.${POD_NAMESPACE}.svc.cluster.local:50061" init-addr none check inter 2s fall 2 rise 1
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: embert-balancer
  labels: {app.kubernetes.io/name: embert-balancer}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: embert-balancer}
  template:
    metadata:
      labels: {app.kubernetes.io/name: embert-balancer}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 99}
      containers:
        - name: haproxy
          image: docker.io/library/haproxy:2.6
          command: [haproxy, -W, -db, -f, /usr/local/etc/haproxy/haproxy.cfg]
          env:
            - name: POD_NAMESPACE
              valueFrom:
                fieldRef: {fieldPath: metadata.namespace}
          ports:
            - {name: embertd, containerPort: 50050}
            - {name: embert-sim, containerPort: 50060}
          readinessProbe:
            tcpSocket: {port: embertd}
            periodSeconds: 5
          resources:
            requests: {cpu: 500m, memory: 128Mi}
          volumeMounts:
            - {name: config, mountPath: /usr/local/etc/haproxy, readOnly: true}
      volumes:
        - name: config
          configMap: {name: embert-balancer}
---
apiVersion: v1
kind: Service
metadata:
  name: embert-balancer
  labels: {app.kubernetes.io/name: embert-balancer}
spec:
  selector: {app.kubernetes.io/name: embert-balancer}
  ports:
    - {name: embertd, port: 50050, targetPort: embertd}
    - {name: embert-sim, port: 50060, targetPort: embert-sim}
