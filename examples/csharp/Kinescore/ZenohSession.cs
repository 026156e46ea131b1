// A Zenoh session for C#: open, subscribe, receive, get, put, close — the calls a kinescore client
// needs, through kinescore_native. KinescoreClient builds the kinescore protocol on top of it; use this
// class directly for keys of your own.
//
// Zenoh's threads never call into C#: the native library files every value received, in arrival
// order across all subscriptions, in one queue per session, and C# takes them out on a thread of its
// choosing — Poll() from a game's frame update (handlers then run on the main thread), or the
// background thread StartReceiving() starts. Handlers run one at a time, in the order the values came.

using System;
using System.Collections.Generic;
using System.Runtime.InteropServices;
using System.Text;
using System.Threading;

namespace Kinescore
{
    /// <summary>One reply to a get: a value (Ok) or the payload of an error reply.</summary>
    public sealed class Reply
    {
        public bool Ok { get; private set; }
        /// <summary>The key of the value (empty for an error reply).</summary>
        public string Key { get; private set; }
        public byte[] Payload { get; private set; }

        public Reply(bool ok, string key, byte[] payload) { Ok = ok; Key = key; Payload = payload; }
    }

    public sealed class ZenohSession : IDisposable
    {
        IntPtr handle;
        GCHandle self;  // handed to ksn_drain as its context
        readonly object gate = new object();
        readonly object draining = new object();
        readonly Dictionary<ulong, Action<string, byte[]>> handlers = new Dictionary<ulong, Action<string, byte[]>>();
        readonly List<Subscription> subscriptions = new List<Subscription>();
        ulong lastTag;
        Thread receiver;
        volatile Thread drainingThread;  // the thread inside ksn_drain, running handlers
        volatile bool stopping;
        bool closeRequested;

        /// <summary>An exception thrown by a subscription's handler (it never reaches the native library);
        /// written to the standard error when nothing listens here.</summary>
        public event Action<Exception> HandlerFailed;

        ZenohSession(IntPtr handle)
        {
            this.handle = handle;
            self = GCHandle.Alloc(this);
        }

        /// <summary>Opens a session from a Zenoh JSON5 configuration (see Config for the usual one).</summary>
        public static ZenohSession Open(string configJson5)
        {
            Native.EnsureLoaded();
            IntPtr handle;
            Native.Check(Native.ksn_open(Native.Utf8z(configJson5), out handle), "opening a Zenoh session");
            return new ZenohSession(handle);
        }

        /// <summary>The configuration of a game client: `mode` "client" (to a router or to `kinescore serve`'s
        /// listening endpoint) or "peer", the endpoints to connect to, and no multicast scouting since they
        /// are explicit.</summary>
        public static string Config(string mode, IEnumerable<string> connect)
        {
            var endpoints = new List<object>();
            foreach (string endpoint in connect) endpoints.Add(endpoint);
            var config = new Dictionary<string, object>
            {
                { "mode", mode },
                { "connect", new Dictionary<string, object> { { "endpoints", endpoints } } },
                { "scouting", new Dictionary<string, object> { { "multicast", new Dictionary<string, object> { { "enabled", false } } } } },
            };
            return Json.Write(config);  // JSON is JSON5
        }

        IntPtr Handle
        {
            get
            {
                if (handle == IntPtr.Zero) throw new ObjectDisposedException("ZenohSession");
                return handle;
            }
        }

        /// <summary>Values dropped because nobody took them out of the queue (65536 wait there at most).</summary>
        public ulong Dropped { get { return Native.ksn_dropped(Handle); } }

        /// <summary>Calls `handler(key, payload)`, from Poll or the receiving thread, for every value put on
        /// `keyExpr` (wildcards allowed).</summary>
        public Subscription Subscribe(string keyExpr, Action<string, byte[]> handler)
        {
            if (handler == null) throw new ArgumentNullException("handler");
            lock (gate)
            {
                ulong tag = ++lastTag;
                IntPtr subscriber;
                Native.Check(Native.ksn_subscribe(Handle, Native.Utf8z(keyExpr), tag, out subscriber), "subscribing to " + keyExpr);
                handlers[tag] = handler;
                var subscription = new Subscription(this, keyExpr, tag, subscriber);
                subscriptions.Add(subscription);
                return subscription;
            }
        }

        /// <summary>Runs the handlers of the values received so far (at most `maxValues`) on this thread, and
        /// returns how many it ran: call it once per frame from the game's update.</summary>
        public int Poll(int maxValues = 1000)
        {
            return Drain(0, maxValues);
        }

        /// <summary>Starts a background thread that runs the handlers as values arrive.</summary>
        public void StartReceiving()
        {
            lock (gate)
            {
                if (receiver != null) return;
                IntPtr unused = Handle;  // throws once disposed
                receiver = new Thread(() =>
                {
                    while (!stopping) Drain(100, 256);
                }) { IsBackground = true, Name = "kinescore receiver" };
                receiver.Start();
            }
        }

        int Drain(ulong timeoutMs, int maxValues)
        {
            lock (draining)
            {
                if (handle == IntPtr.Zero) return 0;
                int count;
                drainingThread = Thread.CurrentThread;
                try
                {
                    count = Native.Check(
                        Native.ksn_drain(handle, timeoutMs, (uint)Math.Max(0, maxValues), OnValueCallback, GCHandle.ToIntPtr(self)),
                        "receiving");
                }
                finally
                {
                    drainingThread = null;
                    if (closeRequested) Close();
                }
                return count;
            }
        }

        /// <summary>Sends a query (with an optional payload, sent as JSON) and returns every reply that came
        /// within `timeout`. Blocks: in a game, call it off the main thread (Task.Run).</summary>
        public List<Reply> Get(string selector, byte[] payload, TimeSpan timeout)
        {
            var replies = new List<Reply>();
            GCHandle context = GCHandle.Alloc(replies);
            try
            {
                int length = payload == null ? 0 : payload.Length;
                Native.Check(
                    Native.ksn_get(Handle, Native.Utf8z(selector), payload, (UIntPtr)length, (ulong)Math.Max(0, timeout.TotalMilliseconds),
                        OnReplyCallback, GCHandle.ToIntPtr(context)),
                    "querying " + selector);
            }
            finally
            {
                context.Free();  // ksn_get calls back only before it returns
            }
            return replies;
        }

        /// <summary>Puts `payload` (JSON) on `key`.</summary>
        public void Put(string key, byte[] payload)
        {
            if (payload == null) throw new ArgumentNullException("payload");
            Native.Check(Native.ksn_put(Handle, Native.Utf8z(key), payload, (UIntPtr)payload.Length), "putting on " + key);
        }

        /// <summary>Stops the receiving thread, undeclares every subscription and closes the session. From a
        /// handler, the session closes once that handler returns.</summary>
        public void Dispose()
        {
            Thread running;
            lock (gate)
            {
                if (handle == IntPtr.Zero || stopping) return;
                stopping = true;
                running = receiver;
            }
            if (drainingThread == Thread.CurrentThread)
            {
                closeRequested = true;  // inside ksn_drain, which still uses the session: Drain closes it
                return;
            }
            if (running != null) running.Join();
            lock (draining) Close();
        }

        void Close()
        {
            lock (gate)
            {
                if (handle == IntPtr.Zero) return;
                foreach (Subscription subscription in subscriptions.ToArray()) subscription.Dispose();
                IntPtr closing = handle;
                handle = IntPtr.Zero;
                self.Free();
                Native.Check(Native.ksn_close(closing), "closing the Zenoh session");
            }
        }

        internal void Forget(Subscription subscription)
        {
            lock (gate)
            {
                subscriptions.Remove(subscription);
                handlers.Remove(subscription.Tag);
            }
            Native.Check(Native.ksn_unsubscribe(subscription.NativeHandle), "undeclaring the subscriber on " + subscription.KeyExpr);
        }

        void Deliver(ulong tag, string key, byte[] payload)
        {
            Action<string, byte[]> handler;
            lock (gate)
            {
                if (!handlers.TryGetValue(tag, out handler)) return;  // filed before its subscription was disposed
            }
            try
            {
                handler(key, payload);
            }
            catch (Exception error)
            {
                // An exception must not unwind into the native library's frames.
                Action<Exception> failed = HandlerFailed;
                if (failed != null) failed(error);
                else Console.Error.WriteLine("kinescore: a Zenoh handler failed: " + error);
            }
        }

        // The callbacks are static methods held in static fields: IL2CPP can call back only into static
        // methods, and the delegates must outlive every native call that holds them. Both run on the
        // thread that called ksn_drain or ksn_get, during that call.
        static readonly Native.ValueCallback OnValueCallback = OnValue;
        static readonly Native.ReplyCallback OnReplyCallback = OnReply;

        [MonoPInvokeCallback(typeof(Native.ValueCallback))]
        static void OnValue(IntPtr context, ulong tag, IntPtr key, UIntPtr keyLength, IntPtr payload, UIntPtr payloadLength)
        {
            try
            {
                var session = (ZenohSession)GCHandle.FromIntPtr(context).Target;
                session.Deliver(tag, Encoding.UTF8.GetString(Native.Copy(key, keyLength)), Native.Copy(payload, payloadLength));
            }
            catch (Exception error)
            {
                Console.Error.WriteLine("kinescore: delivering a value failed: " + error);
            }
        }

        [MonoPInvokeCallback(typeof(Native.ReplyCallback))]
        static void OnReply(IntPtr context, int ok, IntPtr key, UIntPtr keyLength, IntPtr payload, UIntPtr payloadLength)
        {
            try
            {
                var replies = (List<Reply>)GCHandle.FromIntPtr(context).Target;
                replies.Add(new Reply(ok != 0, Encoding.UTF8.GetString(Native.Copy(key, keyLength)), Native.Copy(payload, payloadLength)));
            }
            catch (Exception error)
            {
                Console.Error.WriteLine("kinescore: reading a reply failed: " + error);
            }
        }
    }

    /// <summary>A live subscription; Dispose undeclares it.</summary>
    public sealed class Subscription : IDisposable
    {
        readonly ZenohSession session;
        bool disposed;

        public string KeyExpr { get; private set; }
        internal ulong Tag { get; private set; }
        internal IntPtr NativeHandle { get; private set; }

        internal Subscription(ZenohSession session, string keyExpr, ulong tag, IntPtr nativeHandle)
        {
            this.session = session;
            KeyExpr = keyExpr;
            Tag = tag;
            NativeHandle = nativeHandle;
        }

        public void Dispose()
        {
            lock (this)
            {
                if (disposed) return;
                disposed = true;
            }
            session.Forget(this);
        }
    }
}
