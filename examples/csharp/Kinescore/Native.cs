// P/Invoke declarations of kinescore_native (examples/csharp/native: a small Rust library over the
// zenoh crate; include/kinescore_native.h has the same functions in C). The library file is
// libkinescore_native.so (Linux, Android), libkinescore_native.dylib (macOS) or kinescore_native.dll
// (Windows); Mono, Unity and .NET find each of them under the one name "kinescore_native".
//
// Strings go down as NUL-terminated UTF-8 byte arrays (not string marshalling, whose encoding differs
// between Mono, .NET Framework and .NET on Windows); keys and payloads come up as pointer + length.

using System;
using System.Runtime.InteropServices;
using System.Text;

namespace Kinescore
{
    /// <summary>IL2CPP (Unity's ahead-of-time compiler) needs this mark, recognised by its name, on every
    /// static method that native code calls back; Mono and .NET ignore it.</summary>
    [AttributeUsage(AttributeTargets.Method)]
    sealed class MonoPInvokeCallbackAttribute : Attribute
    {
        public MonoPInvokeCallbackAttribute(Type delegateType) { DelegateType = delegateType; }
        public Type DelegateType { get; private set; }
    }

    static class Native
    {
        const string Library = "kinescore_native";
        public const uint AbiVersion = 1;

        [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
        public delegate void ValueCallback(IntPtr context, ulong tag, IntPtr key, UIntPtr keyLength, IntPtr payload, UIntPtr payloadLength);

        [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
        public delegate void ReplyCallback(IntPtr context, int ok, IntPtr key, UIntPtr keyLength, IntPtr payload, UIntPtr payloadLength);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern uint ksn_abi_version();

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern UIntPtr ksn_last_error(byte[] buffer, UIntPtr capacity);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_open(byte[] configJson5, out IntPtr session);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_close(IntPtr session);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_subscribe(IntPtr session, byte[] keyExpr, ulong tag, out IntPtr subscriber);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_drain(IntPtr session, ulong timeoutMs, uint maxValues, ValueCallback callback, IntPtr context);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern ulong ksn_dropped(IntPtr session);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_unsubscribe(IntPtr subscriber);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_put(IntPtr session, byte[] key, byte[] payload, UIntPtr payloadLength);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        public static extern int ksn_get(IntPtr session, byte[] selector, byte[] payload, UIntPtr payloadLength, ulong timeoutMs, ReplyCallback callback, IntPtr context);

        public static byte[] Utf8z(string text)
        {
            if (text == null) throw new ArgumentNullException("text");
            return Encoding.UTF8.GetBytes(text + "\0");
        }

        public static byte[] Copy(IntPtr pointer, UIntPtr length)
        {
            var bytes = new byte[(int)length.ToUInt64()];
            if (bytes.Length > 0) Marshal.Copy(pointer, bytes, 0, bytes.Length);
            return bytes;
        }

        /// <summary>Throws with the native library's reason when `result` is negative; returns it otherwise.</summary>
        public static int Check(int result, string doing)
        {
            if (result >= 0) return result;
            var buffer = new byte[1024];
            int length = (int)Math.Min(ksn_last_error(buffer, (UIntPtr)buffer.Length).ToUInt64(), (ulong)buffer.Length - 1);
            throw new ZenohException(doing + ": " + Encoding.UTF8.GetString(buffer, 0, length));
        }

        static bool checkedVersion;

        /// <summary>Loads the library and checks it is the version these declarations were written for.</summary>
        public static void EnsureLoaded()
        {
            if (checkedVersion) return;
            uint version;
            try
            {
                version = ksn_abi_version();
            }
            catch (DllNotFoundException e)
            {
                throw new ZenohException(
                    "cannot load the native library kinescore_native (libkinescore_native.so / .dylib / kinescore_native.dll): "
                    + "build it with scripts/build_csharp.sh and put it next to the program, or in Unity under Plugins/<platform>/ ("
                    + e.Message + ")");
            }
            if (version != AbiVersion)
                throw new ZenohException("kinescore_native has ABI version " + version + ", this Kinescore.dll needs " + AbiVersion + ": rebuild them together");
            checkedVersion = true;
        }
    }

    /// <summary>A Zenoh call that failed (the session could not open, a key expression is invalid, ...).</summary>
    public sealed class ZenohException : Exception
    {
        public ZenohException(string message) : base(message) { }
    }
}
